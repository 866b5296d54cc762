"""``wavecosim critical-delay`` as a user runs it: the linearized scan feeding the runs (its
default mode), several placements in one call, the "lower" outcome, the fall-back to bisection,
and the refusal of ``--linear-only`` with ``--runs-only`` (cosim/app/studies/critical_delay.py,
linear_scan.py, sweep_commands.py).

The expectations are the README's thresholds of law (3) with the default robot, which other
tests establish independently (test_stability: the linearization converges at 3.5 ms and has
two growing modes from 3.6 ms; law (3) "on C#2" converges at 0.1 ms only; test_sweep: 8 s
runs either side of 3.6 and 4.9 ms). The runs here last 1 s (``--set stop=1``) through the
Python FMUs: long enough for each verdict used below, as measured once on the compiled and
Python FMUs alike (stop = 1 s):

* law (3) on C#1: 3.3-3.5 ms not converged, *decaying* (-5.7, -3.2, -0.84 1/s); 3.6 and
  3.7 ms *growing* (+1.29, +3.1 1/s); none diverged;
* law (3) on C#2: 0.1 ms converged; 0.2 and 0.3 ms diverged;
* law (3) cross, and on C#1: 0.2 and 0.3 ms converged;

so "decaying" counts as converging (`critical_delay.run_class`) and each threshold below lies
where the README puts it. ``--workers 0`` keeps every scan and run in this process.
"""

from __future__ import annotations

import json
import re

import pytest

from wavecosim.cosim.app.cli.cli import main
from wavecosim.cosim.app.studies.critical_delay import critical_delay

#: The README's linearized growth rate of law (3) on C#1 just past its critical delay, 3.6 ms
#: ("+1.29 1/s at 26.4 Hz just past the threshold").
README_RATE_3_6_MS = 1.29


def _critical_delay(tmp_path, capsys, *args):
    code = main(["critical-delay", *args, "--workers", "0", "--out", str(tmp_path)])
    out = capsys.readouterr()
    report = json.loads((tmp_path / "critical_delay.json").read_text())
    return code, out, report


def test_default_mode_checks_the_linearized_threshold_with_two_runs(tmp_path, fmu_dir, capsys):
    """``critical-delay fig8 --placement law_on_c1 --between 0.0034:0.0037 --set stop=1``:
    the linearized scan finds 3.4 and 3.5 ms converging and two growing modes at 3.6 and 3.7
    ms, so the linearized critical delay is 3.6 ms; it is handed to the runs, which check it
    with exactly the two runs either side (3.5 ms converging, 3.6 ms not) and then look for a
    divergence up to 3.7 ms: one more run, which does not diverge (the README: from 4.9 ms).
    Three runs in all, in that order, no bisection. The run at 3.6 ms grows at the
    linearization's rate, +1.29 1/s (README), within 10 % (the tolerance test_stability
    holds nonlinear runs to). The printed lines say both results; the JSON file holds the
    same."""
    code, out, report = _critical_delay(
        tmp_path, capsys, "fig8", "--placement", "law_on_c1", "--between", "0.0034:0.0037",
        "--set", "stop=1", "--fmus", str(fmu_dir))
    assert code == 0, out.err
    (scan,) = report["linearized"]
    assert scan["placement"] == "law_on_c1"
    assert scan["delays"] == pytest.approx([0.0034, 0.0035, 0.0036, 0.0037], abs=1e-12)
    assert scan["growing"] == [0, 0, 2, 2] and scan["errors"] == {}
    assert scan["critical"] == pytest.approx(0.0036, abs=1e-12)
    (search,) = report["runs"]["searches"]
    assert search["linearized"] == scan["critical"]            # the scan fed the runs
    assert search["stop"] == 1.0 and search["outcome"] == "done"
    assert [r[0] for r in search["runs"]] == pytest.approx([0.0035, 0.0036, 0.0037], abs=1e-12)
    assert [r[1] for r in search["runs"]] == ["converging", "not-converging", "not-converging"]
    assert [r[3] for r in search["runs"]] == ["decaying", "growing", "growing"]
    assert search["runs"][1][4] == pytest.approx(README_RATE_3_6_MS, rel=0.10)
    conv, div = search["stops_converging"], search["diverges"]
    assert (conv["outcome"], conv["checked"]) == ("found", "linearized")
    assert (conv["first"], conv["before"]) == pytest.approx((0.0036, 0.0035), abs=1e-12)
    assert (div["outcome"], div["first"]) == ("none", None)
    assert div["before"] == pytest.approx(0.0037, abs=1e-12)
    text = out.out
    assert re.search(r"law_on_c1 \(linearized, every sample of 3\.4-3\.7 ms, [\d.]+ s\): "
                     r"converges over 3\.4-3\.5 ms; first growing mode at T_d = 3\.6 ms\n", text)
    assert re.search(r"law_on_c1 \(runs\): stops converging from 3\.6 ms \(not at 3\.5 ms, as "
                     r"linearized\); does not diverge up to 3\.7 ms \(3 runs, [\d.]+ s\)\n", text)
    assert "reference-law-on-c1: the scenario's own runs (stop = 1 s), over [3.4, 3.7] ms " \
           "in whole samples (dt = 0.1 ms)" in text
    assert "--set: stop=1" in text


def test_several_placements_in_one_call_and_the_lower_outcome(tmp_path, fmu_dir, capsys):
    """``critical-delay fig8 --between 0.0002:0.0003 --set stop=1`` (every placement, the
    default): three scans and three searches side by side, in the order law_on_c1, cross,
    law_on_c2. Law (3) on C#1 and cross converge at both delays (linearized: no growing mode;
    runs: the one run at 0.3 ms converges, so "converges up to 0.3 ms" and no divergence,
    1 run each). Law (3) on C#2 has its critical delay at two samples (0.2 ms, README and
    test_stability), which is the range's lower bound: no hint strictly inside the range, so
    the search runs 0.3 ms (diverged) and then 0.2 ms (diverged too): the outcome is "lower",
    past the threshold already at 0.2 ms, for stopping to converge and for diverging alike
    (the second search starts where the first stopped and reuses both runs: 2 runs)."""
    code, out, report = _critical_delay(
        tmp_path, capsys, "fig8", "--between", "0.0002:0.0003", "--set", "stop=1",
        "--fmus", str(fmu_dir))
    assert code == 0, out.err
    order = ["law_on_c1", "cross", "law_on_c2"]
    assert [s["placement"] for s in report["linearized"]] == order
    assert [s["placement"] for s in report["runs"]["searches"]] == order
    scans = {s["placement"]: s for s in report["linearized"]}
    searches = {s["placement"]: s for s in report["runs"]["searches"]}
    for placement in ("law_on_c1", "cross"):
        assert scans[placement]["growing"] == [0, 0] and scans[placement]["critical"] is None
        s = searches[placement]
        assert s["linearized"] is None
        assert [r[:3] for r in s["runs"]] == [[0.0003, "converging", "converged"]]
        assert s["stops_converging"]["outcome"] == s["diverges"]["outcome"] == "none"
        assert s["stops_converging"]["before"] == pytest.approx(0.0003, abs=1e-12)
    assert scans["law_on_c2"]["growing"][0] > 0
    assert scans["law_on_c2"]["critical"] == pytest.approx(0.0002, abs=1e-12)
    s = searches["law_on_c2"]
    assert [r[:3] for r in s["runs"]] == [[0.0003, "diverged", "diverged"],
                                          [0.0002, "diverged", "diverged"]]
    for threshold in (s["stops_converging"], s["diverges"]):
        assert threshold["outcome"] == "lower" and threshold["checked"] == ""
        assert threshold["first"] == pytest.approx(0.0002, abs=1e-12)
        assert threshold["before"] is None
    text = out.out
    assert re.search(r"law_on_c1 \(runs\): converges up to 0\.3 ms; does not diverge up to "
                     r"0\.3 ms \(1 run, ", text)
    assert re.search(r"cross \(runs\): converges up to 0\.3 ms; does not diverge up to 0\.3 ms "
                     r"\(1 run, ", text)
    assert re.search(r"law_on_c2 \(runs\): stops converging already at 0\.2 ms; diverges "
                     r"already at 0\.2 ms \(2 runs, ", text)
    assert "law_on_c2 (linearized, every sample of 0.2-0.3 ms" in text
    assert "converges over nowhere; first growing mode at T_d = 0.2 ms" in text


#: Law (3) on C#1 over 3.3-3.7 ms, 1 s runs: converging up to 3.5 ms, not from 3.6 ms.
#: Bisection of [3.3, 3.7] ms (33..37 samples) once 37 is past and 33 is not: mid 35 (not
#: past), then mid 36 (past): the threshold 36 found in two more runs.
BISECTED = [0.0037, 0.0033, 0.0035, 0.0036]


@pytest.mark.parametrize("how", ["hint-disagrees", "runs-only"])
def test_falls_back_to_bisection_when_the_linearization_cannot_be_used(tmp_path, fmu_dir,
                                                                       capsys, how):
    """The stop-converging threshold is bisected when no linearization is there to check:

    * ``hint-disagrees``: a linearized critical delay of 3.4 ms is given (the library call),
      but its two runs (3.3 and 3.4 ms) both converge, disagreeing with it; the search then
      bisects [3.3, 3.7] ms: runs at 3.7 (not converging), 3.3 (already run: not run again),
      3.5, 3.6;
    * ``runs-only``: ``critical-delay ... --runs-only`` (no scan at all) bisects the same
      range from the start: 3.7, 3.3, 3.5, 3.6 ms.

    Either way the threshold is found between 3.5 and 3.6 ms (the README's, from 8 s runs),
    marked as bisected (not "as linearized"), in ceil(log2(37 - 33)) = 2 runs past the two
    ends, no delay run twice, and no divergence up to 3.7 ms (the 3.7 ms run is reused, no
    further run)."""
    if how == "hint-disagrees":
        (search,) = critical_delay("fig8", ["law_on_c1"], (0.0033, 0.0037),
                                   fixed={"stop": 1.0}, workers=0, fmu_dir=fmu_dir,
                                   linearized={"law_on_c1": 0.0034})
        runs = [r[0] for r in search.runs]
        conv, div = search.stops_converging, search.diverges
        assert runs == pytest.approx([0.0033, 0.0034] + [d for d in BISECTED if d != 0.0033],
                                     abs=1e-12)
        found = (conv.outcome, conv.checked, conv.first, conv.before, div.outcome, div.before)
    else:
        code, out, report = _critical_delay(
            tmp_path, capsys, "fig8", "--placement", "law_on_c1", "--between", "0.0033:0.0037",
            "--set", "stop=1", "--fmus", str(fmu_dir), "--runs-only")
        assert code == 0, out.err
        assert report["linearized"] == []
        (search,) = report["runs"]["searches"]
        assert search["linearized"] is None
        runs = [r[0] for r in search["runs"]]
        assert runs == pytest.approx(BISECTED, abs=1e-12)
        conv, div = search["stops_converging"], search["diverges"]
        found = (conv["outcome"], conv["checked"], conv["first"], conv["before"],
                 div["outcome"], div["before"])
        assert re.search(r"law_on_c1 \(runs\): stops converging from 3\.6 ms \(not at 3\.5 ms\); "
                         r"does not diverge up to 3\.7 ms \(4 runs, ", out.out)
        assert "(linearized," not in out.out                   # no scan was made
    assert found == ("found", "", pytest.approx(0.0036, abs=1e-12),
                     pytest.approx(0.0035, abs=1e-12), "none", pytest.approx(0.0037, abs=1e-12))
    assert len(runs) == len(set(runs))                   # no delay run twice


def test_linear_only_with_runs_only_is_refused_naming_both(tmp_path, capsys):
    """``--linear-only --runs-only`` leaves nothing to do: exit 2, one line on stderr naming
    both options, nothing printed on stdout, no JSON written (the refusal comes before the
    scan: this test takes no time)."""
    code = main(["critical-delay", "fig8", "--linear-only", "--runs-only", "--workers", "0",
                 "--out", str(tmp_path / "out")])
    out = capsys.readouterr()
    assert code == 2
    assert out.err == "wavecosim: error: --linear-only and --runs-only exclude each other\n"
    assert out.out == ""
    assert not (tmp_path / "out").exists()


def test_every_k_samples_then_the_bracket_finds_the_same_threshold(tmp_path, capsys):
    """``--every 10`` over 0-5 ms linearizes law (3) on C#1 at 0, 1, ... 5 ms, then each
    sample of the bracket 3.1-3.9 ms (the last converging coarse delay 3 ms, the first growing
    one 4 ms): the first growing mode at 3.6 ms, as every sample finds it, from 15
    linearizations instead of 51; the report says how it sampled."""
    code, out, report = _critical_delay(tmp_path, capsys, "fig8", "--placement", "law_on_c1",
                                        "--between", "0:0.005", "--every", "10",
                                        "--linear-only")
    assert code == 0
    (scan,) = report["linearized"]
    assert scan["every"] == 10 and scan["critical"] == pytest.approx(0.0036)
    want = [k * 1e-3 for k in range(0, 4)] + [3.1e-3 + k * 1e-4 for k in range(9)] + \
        [4e-3, 5e-3]
    assert scan["delays"] == pytest.approx(want, abs=1e-12)
    assert [g > 0 for g in scan["growing"]] == [d >= 0.0036 - 1e-9 for d in want]
    assert scan["stable_intervals"] == [[0.0, pytest.approx(0.0035)]]
    assert "every 10 samples, then each sample of the bracket" in out.out
