"""GENERATED from protocol/palpation.xml by python -m palp_tools.gen_protocol. DO NOT EDIT."""
PROTOCOL_VERSION = 1
SCHEMA_HASH = 0xA7DCF978
# payload bytes without extension fields (the zero-truncation floor is 1 byte)
MSG_MIN_LEN = {42000: 40, 42001: 47, 42002: 8, 42003: 8, 42004: 8, 42005: 8, 42100: 14, 42101: 28, 42102: 18, 42103: 26, 42104: 21, 42105: 19, 42106: 8, 42107: 47, 42108: 40}
