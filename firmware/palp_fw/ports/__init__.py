# HAL ports: sim (CPython, plant + python-can) and stm32 (MicroPython pyb). The core never
# imports a port; main.py or the caller picks one.
