"""One short experiment end to end through the command: scenario → simulated session → MCAP →
metrics, figure and JSON."""
from __future__ import annotations

import json

from click.testing import CliRunner

from palp_host.commands.experiment import command


def test_quick_step_experiment_writes_log_figure_and_json(tmp_path):
    r = CliRunner().invoke(command, ["run", "seed1-fig8", "--quick", "--out", str(tmp_path), "--json"])
    assert r.exit_code == 0, r.output
    res = json.loads(r.output[r.output.index("{"):])
    assert {p.suffix for p in tmp_path.iterdir()} >= {".mcap", ".png", ".json"}
    assert res["rows"][0]["palp"] is not None
