# A stand-in `pyb` for running the stm32 port under the WebAssembly MicroPython in tests: the
# calls the port makes, recorded, with no hardware. Not a simulator.


def micros():
    import time

    return time.ticks_us()


def hard_reset():
    raise SystemExit("hard_reset")


class Pin:
    def __init__(self, name):
        self.name = name


class ADC:
    def __init__(self, pin):
        self.pin = pin
        self.value = 2000

    def read(self):
        return self.value


class DAC:
    def __init__(self, n, bits=8):
        self.n = n
        self.value = 0

    def write(self, v):
        self.value = v


class _Channel:
    def __init__(self, timer, n, mode, pin):
        self.timer = timer
        self.n = n
        self.width = 0

    def pulse_width(self, w):
        self.width = w


class Timer:
    PWM = 1
    ENC_AB = 2

    def __init__(self, n, freq=None, prescaler=None, period=None):
        self.n = n
        self.cb = None
        self._counter = 0
        self._period = 8399 if period is None else period

    def channel(self, n, mode, pin=None):
        return _Channel(self, n, mode, pin)

    def counter(self, v=None):
        if v is None:
            return self._counter
        self._counter = v

    def period(self):
        return self._period

    def callback(self, cb):
        self.cb = cb


class CAN:
    NORMAL = 0
    MASK = 1
    MASK32 = 2

    def __init__(self, bus, mode, **kw):
        self.kw = kw
        self.sent = []
        self.rx = []

    def setfilter(self, *a, **kw):
        pass

    def send(self, data, can_id, **kw):
        self.sent.append((can_id, bytes(data)))

    def any(self, fifo):
        return len(self.rx) > 0

    def recv(self, fifo, lst, timeout=0):
        can_id, data = self.rx.pop(0)
        lst[0] = can_id
        mv = lst[4]
        for i in range(len(data)):
            mv[i] = data[i]
        lst[4] = mv[:len(data)]
