"""Platform fingerprints in trial records and the comparison of two sweeps (--compare)."""

from __future__ import annotations

import copy
import json
import shutil

import pytest

from desk_tamp.cli import main
from desk_tamp.sim.experiments.compare import compare_records, first_difference, outcome
from desk_tamp.sim.experiments.fingerprint import (
    RESULT_FIELDS,
    platform_differences,
    platform_fingerprint,
    platform_id,
)
from desk_tamp.sim.experiments.sweep import TRIALS_DIR


def test_the_fingerprint_names_cpu_numpy_blas_and_pybullet():
    fp = platform_fingerprint()
    assert set(RESULT_FIELDS) <= set(fp)
    assert fp["cpu"] and fp["packages"]["pybullet"] not in ("", "absent")
    assert fp["packages"]["numpy"] not in ("", "absent") and fp["blas"]["name"]
    assert fp["id"] == platform_id(fp) == platform_id(json.loads(json.dumps(fp)))
    other = copy.deepcopy(fp)
    other["cpu_flags"] = [*fp["cpu_flags"], "avx512f"]
    assert platform_id(other) != fp["id"]
    assert platform_differences(fp, other) == [
        f"cpu_flags: {fp['cpu_flags']!r} -> {other['cpu_flags']!r}"]
    other = dict(fp, cores=(fp["cores"] or 1) * 8)  # more cores: same results
    assert platform_id(other) == fp["id"]


def _record(key: str, status: str = "tidy", wall_s: float = 1.0, platform: str = "p1") -> dict:
    return {"key": key, "status": status, "actions": [{"status": "succeeded", "wall_s": wall_s}],
            "wall_s": wall_s, "trial_wall_s": 2 * wall_s, "real_time_factor": 3 / wall_s,
            "planning": {"calls": 1, "time_s": wall_s}, "code": "c1",
            "platform": {"id": platform, "cpu": platform}}


def test_outcomes_ignore_wall_times_and_fingerprints_only():
    a, b = _record("k", wall_s=1.0), _record("k", wall_s=9.0, platform="p2")
    assert outcome(a) == outcome(b)
    assert first_difference(outcome(a), outcome(_record("k", status="not tidy"))) == "status"
    c = _record("k")
    c["actions"][0]["status"] = "failed"
    assert first_difference(outcome(a), outcome(c)) == "actions[0].status"
    c["actions"].append({"status": "succeeded"})
    assert first_difference(outcome(a), outcome(c)) == "actions[0].status"


def test_comparison_counts_differing_trials_and_platform_changes():
    earlier = [_record("a"), _record("b"), _record("gone")]
    now = [_record("a", wall_s=5.0), _record("b", status="not tidy"), _record("new")]
    cmp = compare_records(now, earlier)
    assert cmp.compared == 2 and cmp.differing == (("b", "status"),)
    assert cmp.only_here == ("new",) and cmp.only_earlier == ("gone",)
    assert cmp.platforms_match and cmp.codes_match
    assert cmp.summary().startswith("1 of 2 trials differ") and "the same platform" in cmp.summary()
    moved = compare_records([_record("a", platform="p2")], earlier)
    assert not moved.platforms_match and "different platforms" in moved.summary()
    assert moved.platform_changes == ("cpu: 'p1' -> 'p2'",)
    assert not moved.differing


def test_compare_needs_an_earlier_sweep_folder(tmp_path, capsys):
    code = main(["bench", "scenes", "C211", "--seeds", "1", "--out", str(tmp_path / "new"),
                 "--compare", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--compare" in err and TRIALS_DIR in err
    assert not (tmp_path / "new").exists()


@pytest.mark.slow
def test_bench_scenes_records_carry_the_platform_and_compare_with_an_earlier_run(
        tmp_path, capfd):
    first = tmp_path / "first"
    assert main(["bench", "scenes", "C211", "--seeds", "1", "--out", str(first)]) == 0
    (path,) = (first / TRIALS_DIR).glob("*.json")
    record = json.loads(path.read_text())
    assert record["platform"]["id"] == platform_fingerprint()["id"]
    assert record["cut_by_time_limit"] is False
    capfd.readouterr()
    # The same folder compared with itself: nothing differs.
    assert main(["bench", "scenes", "C211", "--seeds", "1", "--out", str(first),
                 "--compare", str(first)]) == 0
    assert "0 of 1 trials differ" in capfd.readouterr().err
    # An earlier run on another machine, where the trial ended otherwise.
    earlier = tmp_path / "earlier"
    shutil.copytree(first, earlier)
    (old,) = (earlier / TRIALS_DIR).glob("*.json")
    changed = dict(record, tidy=not record["tidy"],
                   platform=dict(record["platform"], cpu="Other CPU", id="0123456789ab"))
    old.write_text(json.dumps(changed))
    assert main(["bench", "scenes", "C211", "--seeds", "1", "--out", str(first),
                 "--compare", str(earlier)]) == 0
    captured = capfd.readouterr()
    assert "1 of 1 trials differ" in captured.err and "different platforms" in captured.err
    assert "### Comparison with an earlier run" in captured.out
    assert "differs first at tidy" in captured.out and "Other CPU" in captured.out
