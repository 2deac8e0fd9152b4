"""The pry test rig: one traced pry, its text trace, side view and command line."""

from __future__ import annotations

import math

import pytest

from desk_tamp.cli import main
from desk_tamp.sim.experiments.pry_rig import (
    format_trace,
    phase_summaries,
    run_rig,
    sample_phase_is_contact,
    write_side_view,
)


@pytest.fixture(scope="module")
def booklet_pry():
    """The paper's thinnest book (2.5 mm) at asin(t / 0.095 m), seed 0, padded gripper."""
    return run_rig(thickness_m=0.0025, seed=0)


@pytest.mark.slow
def test_the_padded_pry_hooks_under_the_spine_and_stacks_the_booklet(booklet_pry):
    result = booklet_pry
    assert result.stacked, result.problems
    assert 0.003 <= result.gap_m <= 0.007
    assert len(result.outer_fingers) == 2
    phases = {name: (first, last) for name, first, last in phase_summaries(result)}
    contact = next(last for name, (_, last) in phases.items()
                   if sample_phase_is_contact(name))
    closed = phases["after: gripper close"][1]
    # Relaxed at contact: no pressure, the pads lie straight along the fingers.
    assert all(abs(c) < math.radians(30) for c in contact.pad_curl_rad)
    # Closed: the pressure curls every pad towards its stop, the outer ones under the spine.
    assert len(closed.pad_curl_rad) == 4 and len(closed.tip_depth_m) == 2
    assert all(c > math.radians(60) for c in closed.pad_curl_rad)
    assert all(d > 0.0 for d in closed.tip_depth_m)
    assert any(c.link.endswith("_pad") and c.other == "book" for c in closed.contacts)
    # The pull lifts the book off the table.
    pulled = [s for s in result.samples if s.phase.startswith("pull")]
    assert pulled and max(s.rise_m for s in pulled) > 0.002


@pytest.mark.slow
def test_the_trace_and_side_view_say_what_happened(booklet_pry, tmp_path):
    text = format_trace(booklet_pry)
    assert text.startswith("pry rig: 2.5 mm book")
    assert "contact: the outer fingertip at the spine's bottom edge" in text
    assert "|T|/μN" in text and "pad curl" in text
    assert text.splitlines()[-1].startswith("result: stacked: book1 rests on book2")
    png = tmp_path / "side.png"
    write_side_view(booklet_pry, png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(("args", "field"), [
    (["--thickness-mm", "0"], "--thickness-mm"),
    (["--thickness-mm", "95"], "--thickness-mm"),
    (["--angle-deg", "-3"], "--angle-deg"),
    (["--angle-deg", "nan"], "--angle-deg"),
    (["--png", "side.jpg"], "--png"),
])
def test_the_rig_rejects_bad_input_in_one_line(capsys, args, field):
    assert main(["bench", "pry-rig", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and field in err and "valid" in err
