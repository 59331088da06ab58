"""GENERATED from protocol/palpation.xml by python -m palp_tools.gen_protocol. DO NOT EDIT."""
PROTOCOL_VERSION = 3
SCHEMA_HASH = 0x6AE07054
# payload bytes without extension fields (the zero-truncation floor is 1 byte)
MSG_MIN_LEN = {44000: 40, 44001: 47, 44002: 8, 44003: 8, 44004: 8, 44005: 7, 44006: 7, 44100: 14, 44101: 28, 44102: 18, 44103: 26, 44104: 21, 44105: 19, 44106: 8, 44107: 47, 44108: 40}
