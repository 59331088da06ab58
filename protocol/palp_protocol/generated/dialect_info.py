"""GENERATED from protocol/palpation.xml by python -m palp_tools.gen_protocol. DO NOT EDIT."""
PROTOCOL_VERSION = 1
SCHEMA_HASH = 0xB21E1A2B
