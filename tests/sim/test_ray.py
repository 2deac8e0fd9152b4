"""Sweeps on Ray: `--ray local` gives the records `--workers 2` gives (skipped without Ray)."""

from __future__ import annotations

import pytest

from desk_tamp.cli import main


def test_a_bad_ray_address_is_rejected(tmp_path, capsys):
    code = main(["bench", "scenes", "C321", "--seeds", "1", "--ray", "not an address",
                 "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--ray" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_ray_local_records_equal_the_process_pool_records(tmp_path, capfd):
    pytest.importorskip("ray")
    from desk_tamp.sim.experiments.compare import outcome
    from desk_tamp.sim.experiments.scenes_bench import scene_trials
    from desk_tamp.sim.experiments.sweep import load_records, run_sweep

    specs = scene_trials(names=("C321",), seeds=2)
    pool = run_sweep(specs, out_dir=tmp_path / "pool", workers=2, progress=None)
    assert all(r["status"] != "error" for r in pool), [r.get("reason") for r in pool]
    assert main(["bench", "scenes", "C321", "--seeds", "2", "--workers", "2", "--ray", "local",
                 "--out", str(tmp_path / "ray"), "--compare", str(tmp_path / "pool")]) == 0
    err = capfd.readouterr().err
    assert "0 of 2 trials differ from the earlier run; the same platform" in err
    on_ray = load_records(tmp_path / "ray", [s.key for s in specs])
    assert [outcome(r) for r in on_ray] == [outcome(r) for r in pool]
    assert {r["platform"]["id"] for r in on_ray} == {r["platform"]["id"] for r in pool}
