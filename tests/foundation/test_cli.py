"""Every palp-host command answers --help and the top level answers --version."""
import click
import pytest
from click.testing import CliRunner

from palp_host import __version__
from palp_host.cli import main


def _all_commands(group: click.Group, prefix=()):
    for name, cmd in group.commands.items():
        path = prefix + (name,)
        yield path
        if isinstance(cmd, click.Group):
            yield from _all_commands(cmd, path)


def test_version_is_printed():
    result = CliRunner().invoke(main, ["--version"])
    assert result.exit_code == 0 and __version__ in result.output


def test_top_level_help_lists_run():
    result = CliRunner().invoke(main, ["--help"])
    assert result.exit_code == 0 and "run" in result.output


@pytest.mark.parametrize("path", list(_all_commands(main)), ids=lambda p: " ".join(p))
def test_every_subcommand_has_help(path):
    result = CliRunner().invoke(main, [*path, "--help"])
    assert result.exit_code == 0, result.output
    assert "Usage:" in result.output
