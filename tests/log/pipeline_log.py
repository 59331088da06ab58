"""A log written the way the session writes it, from the real host pipeline on synthetic telemetry."""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np

from palp_host.log import topics
from palp_host.log.writer import LogWriter

SCENARIO = 'name = "replay test"\nauto_tare_after_cycles = 50\n[session]\nrate_hz = 1000.0\n'
MANUAL_TARE = 'name = "manual tare"\nauto_tare_after_cycles = 0\n[session]\nrate_hz = 1000.0\n'


def synthetic_telemetry(n: int, seed: int = 1):
    """n frames at 1 kHz: at rest, then the head-side pressures rise (a push) after frame n/2."""
    rng = np.random.default_rng(seed)
    for i in range(n):
        yield SimpleNamespace(seq=i & 0xFFFF, setpoint_seq=i & 0xFFFF, t_us=1000 * i, status=1, mode=1,
                              link_mm=25.0 + 0.01 * rng.standard_normal(6),
                              p1_kpa=200.0 + (30.0 if i > n // 2 else 0.0) + rng.standard_normal(6),
                              p2_kpa=np.full(6, 200.0), wrench=None)


def write_pipeline_log(folder: Path, n: int = 300, tare_at: int = 50, scenario_text: str = SCENARIO) -> Path:
    """Cycles as the session runs them; the pipeline tares itself (SCENARIO) or, with auto-tare
    off (MANUAL_TARE), the session tares after cycle ``tare_at``. The scenario and its mesh (if
    any) travel as attachments."""
    from palp_host.analysis.replay import build_pipeline
    from palp_host.session.scenario import load_scenario

    scen = folder / "scenario.toml"
    scen.write_text(scenario_text)
    scenario = load_scenario(scen)
    pipeline, surface = build_pipeline(scenario)
    path = folder / "session.mcap"
    attachments = [(scen.name, "application/toml", scen.read_bytes())]
    if scenario.mesh_path is not None:
        attachments.append((scenario.mesh_path.name, "model/stl", scenario.mesh_path.read_bytes()))
    with LogWriter(path, metadata={"palp": {"scenario": scenario.name}}, attachments=attachments) as log:
        log.write_scene(scenario.mesh_path or surface)
        tared = False
        for i, tel in enumerate(synthetic_telemetry(n)):
            t = i * 1_000_000
            cyc = pipeline.step(tel, 1.0 / scenario.session.rate_hz)
            log.write(topics.TELEMETRY, t, topics.telemetry_record(tel))
            log.write(topics.SETPOINT, t, topics.setpoint_record(SimpleNamespace(
                seq=i + 1, mode=1, ref=cyc.ref_mm, vel_mm_s=cyc.vel_mm_s, force_ff_n=cyc.force_ff_n, flags=0,
                soft_dir=cyc.soft_dir, k_soft_n_mm=cyc.k_soft_n_mm, d_soft_n_s_mm=cyc.d_soft_n_s_mm)))
            for topic, rec in topics.cycle_records(cyc):
                log.write(topic, t, rec)
            auto = pipeline.cfg.auto_tare_after_cycles > 0
            if (auto and cyc.tared and not tared) or (not auto and i == tare_at):
                if not auto:
                    pipeline.tare()
                tared = True
                log.event(t, "info", "host", "tare", "observer tared at rest")
    return path
