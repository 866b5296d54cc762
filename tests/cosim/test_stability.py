"""The linearized co-simulation (``wavecosim stability``, SPEC section 10) against the nonlinear
runs it predicts, and the same numbers from both backends."""

from __future__ import annotations

import cmath
import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest

from wavecosim.controllers.task import target_pose
from wavecosim.cosim.app.system.scenarios import build, find_scenario
from wavecosim.cosim.app.studies.stability import _guess_overrides, scenario_linearization
from wavecosim.cosim.app.cli.cli import main
from wavecosim.cosim.linearize import NEUTRAL_TOL, ExecutionMap, jacobian
from wavecosim.plant import PlanarArm


@pytest.mark.parametrize("name, overrides", [("fig8", {}), ("fig13", {})])
def test_both_backends_give_the_same_numbers(fmu_dir, name, overrides):
    """rho, the growth rate and the frequency from the FMUs equal the in-process ones to 1e-6
    relative (the state vectors are the same: they agree exactly here)."""
    a = scenario_linearization(name, overrides, backend="inprocess")
    b = scenario_linearization(name, overrides, backend="fmu", fmu_dir=fmu_dir)
    for key in ("rho", "rho_modes", "growth_rate", "frequency"):
        x, y = getattr(a, key), getattr(b, key)
        assert abs(x - y) <= 1e-6 * max(abs(x), 1e-12), key
    assert (a.size, a.neutral_modes, a.verdict) == (b.size, b.neutral_modes, b.verdict)


def _nonlinear_rate(name, overrides, steps, scale):
    """The linearization, and the growth rate (1/s) of a run of the real co-simulation started
    at the rest state displaced by `scale` along the dominant non-neutral mode: a least-squares
    line through log |x_k - x*| over the run."""
    lin = scenario_linearization(name, overrides)
    scenario = find_scenario(name)
    phi = ExecutionMap(build(scenario, overrides, "inprocess").execution())
    A = jacobian(phi, lin.rest).toarray()
    w, V = np.linalg.eig(A)
    modes = np.flatnonzero(np.abs(np.abs(w) - 1) > NEUTRAL_TOL)
    v = V[:, modes[np.argmax(np.abs(w[modes]))]].real
    ex, algorithm = phi.execution, phi.execution.algorithm
    algorithm.set_state_vector(lin.rest + scale * v / np.max(np.abs(v)))
    dist = []
    for _ in range(steps):
        ex.advance(1)
        dist.append(np.linalg.norm(np.array(algorithm.state_vector()) - lin.rest))
    ex.finish()
    t = np.arange(1, steps + 1) * lin.step
    return lin, np.polyfit(t, np.log(dist), 1)[0]


@pytest.mark.parametrize("name, overrides, steps, scale, verdict", [
    ("fig8", {"T_d": 0.003}, 3000, 1e-6, "converges"),       # law (3) "on C#1", stable
    ("fig8", {}, 2000, 1e-7, "diverges"),                     # Fig. 8, 6 ms
    ("fig13", {}, 3000, 1e-6, "converges"),                   # the wave loop, Section VI
    ("fig9", {"M_v": 0.001}, 6, 1e-10, "diverges"),           # Section V, tiny virtual inertia
])
def test_runs_grow_or_decay_at_the_predicted_rate(name, overrides, steps, scale, verdict):
    """Started from the rest state with a small perturbation, the nonlinear co-simulation grows
    or decays at the linearization's rate ln(rho)/h to within 10 %."""
    lin, rate = _nonlinear_rate(name, overrides, steps, scale)
    assert lin.verdict == verdict
    assert abs(rate - lin.growth_rate) <= 0.10 * abs(lin.growth_rate), (rate, lin.growth_rate)


def test_wave_channel_has_one_neutral_mode_and_law_3_none():
    """The wave loop's rest state is one of a family (the position drift a wave channel leaves
    free): one eigenvalue on the unit circle to 1e-7, set aside for the verdict; law (3) has
    none, and its spectral radius is the verdict's."""
    wave = scenario_linearization("fig13")
    law = scenario_linearization("fig8", {"T_d": 0.003})
    assert wave.neutral_modes == 1 and abs(wave.rho - 1) <= NEUTRAL_TOL and wave.rho_modes < 1
    assert law.neutral_modes == 0 and law.rho == law.rho_modes < 1


def test_the_guess_starts_at_rest_at_the_target():
    """The guess of the rest state (q0 = inverse kinematics of the target, no step) puts the
    tip on the target to 1e-12."""
    over = _guess_overrides(find_scenario("fig8"), {})
    assert over["r_step"] == [0.0, 0.0, 0.0]
    arm = PlanarArm.preset()
    q0 = [75 * math.pi / 180, -math.pi / 2, -math.pi / 4]
    r_d = target_pose(arm.forward_kinematics(q0), [0.1, 0.0, 0.0])
    assert max(abs(a - b) for a, b in zip(arm.forward_kinematics(over["q0"]), r_d)) < 1e-12


def test_stability_command_prints_and_writes_the_numbers(tmp_path):
    """``wavecosim stability fig8 --json --out DIR``: exit 0, the JSON printed equals the file
    and the in-process linearization; a bad --at is refused by argparse (exit 2)."""
    out = subprocess.run([sys.executable, "-m", "wavecosim", "stability", "fig8", "--backend",
                          "inprocess", "--json", "--out", str(tmp_path)], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    printed = json.loads(out.stdout)
    assert printed == json.loads((tmp_path / "reference-law-on-c1.stability.json").read_text())
    lin = scenario_linearization("fig8")
    assert printed["verdict"] == "diverges" and printed["rho"] == lin.rho
    assert printed["growth_rate"] == pytest.approx(23.75, abs=0.05)
    bad = subprocess.run([sys.executable, "-m", "wavecosim", "stability", "fig8", "--at", "end"],
                         capture_output=True, text=True, timeout=600)
    assert bad.returncode == 2 and "invalid choice: 'end'" in bad.stderr


def _run_verdict(overrides):
    built = build("fig8", overrides, "inprocess")
    return built.metrics(built.execution().run())["verdict"]


def test_linearized_critical_delay_of_law_3_on_c1_agrees_with_stability_and_long_runs():
    """Law (3) "on C#1", every sample of 3.3-3.8 ms: the linearization converges up to 3.5 ms
    and has a growing mode from 3.6 ms on; `stability` says the same on both sides; 8 s runs on
    both sides agree (3.5 ms converges, 3.6 ms does not: the sustained oscillation)."""
    from wavecosim.cosim.app.studies.linear_scan import linear_scan
    scan = linear_scan("fig8", "law_on_c1", 0.0033, 0.0038)
    assert scan.delays == pytest.approx([0.0033, 0.0034, 0.0035, 0.0036, 0.0037, 0.0038])
    assert scan.intervals() == [(0.0033, 0.0035)] and scan.critical == 0.0036
    assert scan.growing[3:] == [2, 2, 2] and not scan.errors
    below = scenario_linearization("fig8", {"T_d": 0.0035})
    above = scenario_linearization("fig8", {"T_d": 0.0036})
    assert below.verdict == "converges" and above.verdict == "diverges"
    assert -2.0 < below.growth_rate < 0 < above.growth_rate < 2.0   # both near the threshold
    assert _run_verdict({"T_d": 0.0035, "stop": 8.0}) == "converged"
    assert _run_verdict({"T_d": 0.0036, "stop": 8.0}) == "not-converged"


def test_law_3_on_c2_loses_stability_at_two_samples_and_the_run_diverges_there():
    """Law (3) "on C#2" over 0-0.3 ms: converges at 0 and 0.1 ms only; its run at 0.2 ms
    diverges (stopped by the divergence limit), at 0.1 ms it converges."""
    from wavecosim.cosim.app.studies.linear_scan import linear_scan
    scan = linear_scan("fig8", "law_on_c2", 0.0, 0.0003)
    assert scan.intervals() == [(0.0, 0.0001)] and scan.critical == 0.0002
    assert _run_verdict({"placement": "law_on_c2", "T_d": 0.0002, "stop": 1.0}) == "diverged"
    assert _run_verdict({"placement": "law_on_c2", "T_d": 0.0001, "stop": 2.0}) == "converged"


def test_critical_delay_command_reports_the_linearized_intervals_as_json(tmp_path):
    """``critical-delay fig8 --placement law_on_c1 --between 0.0034:0.0037 --linear-only
    --json``: exit 0, the printed JSON holds the scan (stable interval, critical delay) and
    equals DIR/critical_delay.json; no run was made."""
    out = subprocess.run([sys.executable, "-m", "wavecosim", "critical-delay", "fig8",
                          "--placement", "law_on_c1", "--between", "0.0034:0.0037",
                          "--linear-only", "--json", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report == json.loads((tmp_path / "critical_delay.json").read_text())
    (scan,) = report["linearized"]
    assert scan["placement"] == "law_on_c1" and scan["critical"] == 0.0036
    assert scan["stable_intervals"] == [[0.0034, 0.0035]]
    assert report["runs"]["searches"] == []


def test_run_warns_at_set_up_when_the_linearization_about_the_start_grows(tmp_path, capsys):
    """``run`` linearizes about the start first: fig8 (6 ms) warns on stderr with the growth
    rate and frequency of `stability --at start` (same numbers, in the JSON too), 3 ms does
    not (the JSON says converges), --no-linear-check skips it, and 50 ms of delay (a state of
    more than 1500 entries) is skipped with the reason, not computed."""
    from wavecosim.cosim.app.cli.runs import LINEAR_CHECK_LIMIT
    at_start = scenario_linearization("fig8", at="start")
    cases = {"6ms": [], "3ms": ["--set", "T_d=0.003"], "off": ["--no-linear-check"],
             "long": ["--set", "T_d=0.05"]}
    checks, errs = {}, {}
    for key, extra in cases.items():
        out = tmp_path / key
        assert main(["run", "fig8", "--backend", "inprocess", "--set", "stop=0.02", "--quiet",
                     "--out", str(out), *extra]) == 0
        errs[key] = capsys.readouterr().err
        checks[key] = json.loads((out / "fig8.json").read_text())["linear_check"]
    assert checks["6ms"]["verdict"] == "diverges" and checks["6ms"]["checked"]
    assert checks["6ms"]["growth_rate"] == pytest.approx(at_start.growth_rate, rel=1e-9)
    assert checks["6ms"]["frequency"] == pytest.approx(at_start.frequency, rel=1e-9)
    assert at_start.growth_rate > 1.0
    assert "warning: fig8: linearized about its start" in errs["6ms"]
    assert f"({at_start.growth_rate:.3g} 1/s at {at_start.frequency:.3g} Hz)" in errs["6ms"]
    assert checks["3ms"]["verdict"] == "converges" and "warning" not in errs["3ms"]
    assert checks["off"] is None and "warning" not in errs["off"]
    assert not checks["long"]["checked"] and checks["long"]["state_size"] > LINEAR_CHECK_LIMIT
    assert f"> {LINEAR_CHECK_LIMIT}" in checks["long"]["skipped"] and "warning" not in errs["long"]


@pytest.mark.parametrize("between, message", [
    ("0.00001:0.00002", "--between 1e-05:2e-05 holds no whole number of samples of dt = 0.0001 s"),
    ("0.003:0.001", "--between 0.003:0.001: expected 0 <= lo <= hi (seconds)")])
def test_critical_delay_refuses_a_range_without_a_sample_in_one_line(between, message, capsys):
    """A delay range with no whole sample in it, or reversed, is refused before anything runs
    (the linearized scan too: it used to fail with an IndexError), exit 2, one line."""
    assert main(["critical-delay", "fig8", "--placement", "law_on_c1", "--between", between,
                 "--linear-only", "--workers", "0"]) == 2
    err = capsys.readouterr().err
    assert err == f"wavecosim: error: {message}\n"


@pytest.mark.parametrize("args, message", [
    (["fig13", "--placement", "law_on_c1"],
     "wave-no-virtual-inertia is a wave-variable scenario: --placement applies to the reference "
     "law (3) only"),
    (["fig8", "--set", "T_d=0.003"], "T_d is what critical-delay searches: do not --set it"),
    (["fig8", "--set", "placement=cross"], "give the placement with --placement, not --set")])
def test_critical_delay_refuses_what_it_sets_itself_before_the_scan(args, message, capsys):
    """With --linear-only too (the scan runs first), a placement for a wave scenario, a --set
    T_d or a --set placement is refused in one line, exit 2, nothing computed."""
    assert main(["critical-delay", *args, "--between", "0:0.001", "--linear-only",
                 "--workers", "0"]) == 2
    assert capsys.readouterr().err == f"wavecosim: error: {message}\n"


_HEAD = re.compile(r"^(?P<name>[\w.-]+), linearized at the rest state at the (?P<at>target|start) "
                   r"\((?P<size>\d+) states, h = (?P<h>[\d.e-]+) s\): (?P<verdict>converges|diverges)$")
_RHO = re.compile(r"^  spectral radius (?P<rho>[\d.]+)(?: \((?P<neutral>\d+) neutral mode\(s\), "
                  r"\|lambda\| = 1, set aside; of the others: (?P<others>[\d.]+)\))?$")
_RATE = re.compile(r"^  growth rate (?P<rate>[-+\d.e]+) 1/s, dominant frequency "
                   r"(?P<freq>[\d.e+-]+) Hz$")
_EIG = re.compile(r"^  (?P<re>[-+][\d.]+) (?P<im>[-+][\d.]+)j  \|(?P<abs>[\d.]+)\|$")


def _stability_text(capsys, *args):
    """The lines ``wavecosim stability ... --backend inprocess`` prints, parsed: head, spectral
    radius, growth rate lines as match objects, then the eigenvalue lines."""
    assert main(["stability", *args, "--backend", "inprocess"]) == 0
    out = capsys.readouterr()
    lines = out.out.splitlines()
    assert out.err == "" and len(lines) >= 3, out
    head, rho, rate = _HEAD.match(lines[0]), _RHO.match(lines[1]), _RATE.match(lines[2])
    assert head and rho and rate, lines[:3]
    return head, rho, rate, [_EIG.match(line) for line in lines[3:]]


def test_stability_text_output_and_eigenvalues_of_fig8(capsys):
    """``wavecosim stability fig8 --eigenvalues`` prints the lines a user reads, with the
    README's numbers: law (3) on C#1 at 6 ms diverges at +23.75 1/s (to the 0.01 printed
    there) and 17.4 Hz (to 0.05); 214 states, which is the README's 124 at 3 ms plus the three
    delayed signals' (q2 and q2dot to C#1, tau2 to C#2) 30 more samples each; h = 0.1 ms. The
    printed numbers agree with each other to their printed digits: the growth rate is
    ln(rho)/h, the first eigenvalue's magnitude is rho and its argument / (2 pi h) the
    frequency; eight eigenvalues follow, largest first, the dominant pair conjugate, each
    magnitude |re + i im| of its own parts."""
    head, rho, rate, eigs = _stability_text(capsys, "fig8", "--eigenvalues")
    assert head["name"] == "reference-law-on-c1" and head["at"] == "target"
    assert head["verdict"] == "diverges"
    assert int(head["size"]) == 124 + 3 * 30 and float(head["h"]) == 1e-4
    assert rho["neutral"] is None
    r, g, f = float(rho["rho"]), float(rate["rate"]), float(rate["freq"])
    assert g == pytest.approx(23.75, abs=0.01) and f == pytest.approx(17.4, abs=0.05)
    assert g == pytest.approx(math.log(r) / 1e-4, rel=1e-5)        # 6 printed digits
    assert len(eigs) == 8 and all(eigs), eigs
    z = [complex(float(m["re"]), float(m["im"])) for m in eigs]
    mags = [float(m["abs"]) for m in eigs]
    assert mags == sorted(mags, reverse=True)
    assert all(abs(abs(zi) - a) <= 2e-12 for zi, a in zip(z, mags))
    assert mags[0] == pytest.approx(r, abs=1e-11) and mags[0] > 1.0
    assert z[1] == pytest.approx(z[0].conjugate(), abs=1e-12)
    assert abs(cmath.phase(z[0])) / (2 * math.pi * 1e-4) == pytest.approx(f, rel=1e-5)


def test_stability_at_start_is_the_rest_state_without_the_step(capsys):
    """``wavecosim stability fig8 --at start`` linearizes about the start (the scenario without
    its step) and says so: the same 214 states, still diverging, but at the numbers of the
    README's warning of ``run fig8`` ("+23.5 1/s at 18.9 Hz", to the digits printed there),
    which differ from the target's (+23.75 1/s at 17.4 Hz): another pose, another loop gain;
    without --eigenvalues no eigenvalue line is printed."""
    head, rho, rate, eigs = _stability_text(capsys, "fig8", "--at", "start")
    assert head["at"] == "start" and head["verdict"] == "diverges"
    assert int(head["size"]) == 214 and eigs == []
    g, f = float(rate["rate"]), float(rate["freq"])
    assert g == pytest.approx(23.5, abs=0.05) and f == pytest.approx(18.9, abs=0.05)
    assert g == pytest.approx(math.log(float(rho["rho"])) / 1e-4, rel=1e-5)


def test_stability_text_sets_the_wave_loops_neutral_mode_aside(capsys):
    """``wavecosim stability fig13``: the wave loop's one neutral mode is named on the spectral
    radius line (|lambda| = 1 to NEUTRAL_TOL) and set aside; the verdict and the growth rate
    (-10.02 1/s, README) are those of the others' radius, ln(others)/h, with a real dominant
    mode (0 Hz); 175 states (README)."""
    head, rho, rate, _ = _stability_text(capsys, "fig13")
    assert head["name"] == "wave-no-virtual-inertia" and head["verdict"] == "converges"
    assert int(head["size"]) == 175
    assert rho["neutral"] == "1" and abs(float(rho["rho"]) - 1.0) <= NEUTRAL_TOL
    others = float(rho["others"])
    assert others < 1.0
    assert float(rate["rate"]) == pytest.approx(-10.02, abs=0.01)
    assert float(rate["rate"]) == pytest.approx(math.log(others) / 1e-4, rel=1e-5)
    assert float(rate["freq"]) == 0.0
