"""palp_protocol: the palp wire protocol on the host side.

Modules (protocol/README.md is the wire spec):
    schema     PROTOCOL_VERSION, SCHEMA_HASH, schema_hash_from_xml
    ids        CAN identifier layout: make_id, parse_id
    frames     real-time frames: Setpoint/Telemetry dataclasses, encode_setpoint, encode_telemetry,
               decode_frame (never raises)
    ctrlplane  control plane: MAVLink 2 packets (mavgen codec, signing) segmented over CAN
    transport  Transport(bus, node, fd, secret_key): the non-blocking python-can endpoint
    budget     worst-case bus load with bit stuffing
    generated  mavgen output (committed; regenerate with python -m palp_tools.gen_protocol)
"""
