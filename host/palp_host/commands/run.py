"""palp-host run: a palpation session (placeholder until the session lands)."""
import click


@click.command("run")
@click.option("--sim", is_flag=True, help="Run against the in-process simulated board.")
def command(sim: bool) -> None:
    """Run a palpation session."""
    raise click.ClickException("PLACEHOLDER: the session is being built")
