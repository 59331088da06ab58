"""The committed generated files are exactly what the generator makes from the XML."""
from palp_protocol import schema
from palp_protocol.generated import dialect_info
from palp_tools import gen_protocol


def test_committed_generated_files_match_a_fresh_generation():
    problems = gen_protocol.stale_files()
    assert not problems, "run `python -m palp_tools.gen_protocol`:\n" + "\n".join(problems)


def test_baked_schema_hash_is_the_hash_of_the_xml():
    assert dialect_info.SCHEMA_HASH == schema.schema_hash_from_xml(schema.DIALECT_XML)


def test_firmware_codec_carries_the_same_hash_and_version():
    from palp_fw import codec

    assert codec.SCHEMA_HASH == schema.SCHEMA_HASH
    assert codec.PROTOCOL_VERSION == schema.PROTOCOL_VERSION


def test_generator_check_mode_reports_up_to_date(capsys):
    assert gen_protocol.main(["--check"]) == 0


def test_generator_names_a_missing_xml(tmp_path, capsys):
    assert gen_protocol.main(["--xml", str(tmp_path / "nope.xml")]) == 2
    assert "nope.xml: dialect XML not found" in capsys.readouterr().err
