"""Networks on a scenario's link (SPEC 9, issue 17): network components in place of the delayed
connections, their equality with the delay lines, the FMU, the monitors, and the refusals."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from wavecosim.cosim.app.system.scenarios import build
from wavecosim.cosim.errors import ConfigurationError, PerSampleLoopNote
from wavecosim.parameters import ParameterError

from tests.cosim.test_cli import wavecosim


def run(name, overrides, backend="inprocess", fmu_dir=None):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UserWarning)
        built = build(name, overrides, backend, fmu_dir)
        result = built.execution().run()
    # the steps the scheme adds around a network component are declared: no hidden latency
    # (the note that an in-process run takes the per-sample loop is no latency warning)
    latency = [w for w in caught if "net_" in str(w.message)
               and not issubclass(w.category, PerSampleLoopNote)]
    assert not latency, [str(w.message) for w in latency]
    return built, result


def same(a, b) -> bool:
    """Every column of ``a`` (those of the run without network) equal in ``b`` bit for bit."""
    return all(np.array_equal(a.column(c), b.column(c)) for c in a.columns)


_WAVE = [("fig13", {}), ("fig13", {"algorithm": "jacobi"}), ("wave-virtual-inertia-0.1", {})]
_LAW3 = [("reference-law-on-c1", {"T_d": 0.002}), ("reference-cross", {}),
         ("reference-law-on-c2", {"algorithm": "jacobi"})]
_ZERO, _CONTROLLER = {"loss_policy": "zero"}, {"passivity": "on"}


@pytest.mark.parametrize("name, extra, network",
                         [(n, e, _ZERO) for n, e in _WAVE + _LAW3]
                         + [(n, e, _CONTROLLER) for n, e in _WAVE])   # law (3): refused, below
def test_a_constant_delay_network_equals_the_delay_lines_bit_for_bit(name, extra, network):
    """With no jitter and no loss the network components (here asked for by a policy that
    never applies, or by the passivity controller, which never clips) deliver what the delay
    lines delivered: every recorded column equal bit for bit, under both schemes (the steps
    the scheme adds are taken off the channel), and the controller removed nothing."""
    _, plain = run(name, {"stop": 0.2, **extra})
    built, networked = run(name, {"stop": 0.2, **extra, **network})
    assert any(c.startswith("net_") for c in built.system.components)
    assert same(plain, networked)
    assert networked.column("E_removed")[-1] == 0.0
    assert networked.column("n_lost")[-1] == 0.0


def test_the_network_fmus_equal_the_in_process_blocks_bit_for_bit(fmu_dir):
    """Jitter, bursty loss and the passivity controller, seeded: network.fmu (one per direction)
    and the in-process blocks give the same run, every column bit for bit."""
    over = {"stop": 0.2, "jitter": 3e-3, "p_gb": 0.02, "p_bg": 0.3, "passivity": "on", "seed": 9}
    _, a = run("fig13", over)
    _, b = run("fig13", over, "fmu", fmu_dir)
    assert np.array_equal(a.data, b.data) and a.columns == b.columns
    assert a.column("n_lost")[-1] > 0 and a.column("E_removed")[-1] > 0


def test_the_seed_makes_a_run_reproducible_and_another_seed_changes_it():
    over = {"stop": 0.1, "jitter": 3e-3, "loss": 0.05}
    _, a = run("fig13", {**over, "seed": 1})
    _, b = run("fig13", {**over, "seed": 1})
    _, c = run("fig13", {**over, "seed": 2})
    assert np.array_equal(a.data, b.data)
    assert not np.array_equal(a.column("e_true.x"), c.column("e_true.x"))


def test_each_direction_draws_its_own_stream_seed_and_seed_plus_one():
    """The wave loop's directions are seeded ``seed`` (C#1 -> C#2) and ``seed + 1`` (C#2 ->
    C#1), each its own SplitMix64 (`controllers.rng`): with loss alone every packet draws one
    ``random()``, so each direction's ``n_lost`` column is the running count of ``random() <
    loss`` of its own stream, replayed here (the two streams differ)."""
    from wavecosim.controllers.rng import SplitMix64
    seed, loss = 41, 0.2
    built, r = run("fig13", {"stop": 0.05, "loss": loss, "seed": seed})
    for name, own in (("net_c1_c2", seed), ("net_c2_c1", seed + 1)):
        assert built.system.components[name].block.channel.seed == own
        column = r.column(f"{name}.n_lost")
        g = SplitMix64(own)
        running = np.cumsum([g.random() < loss for _ in range(len(column) + 1)])
        # row i holds the count after the packets sent up to it: one row behind or level
        assert any(np.array_equal(column, np.concatenate([[0] * lag, running])[:len(column)])
                   for lag in (0, 1)), name
    assert not np.array_equal(r.column("net_c1_c2.n_lost"), r.column("net_c2_c1.n_lost"))


def test_bernoulli_loss_loses_its_share_of_the_packets():
    """5 % loss over 2 directions x 3000 packets: n_lost within 4 standard deviations of 300
    (seed 5: 315 with the new generator, measured on 2026-12-19)."""
    _, r = run("fig13", {"stop": 0.3, "loss": 0.05, "seed": 5})
    n, p = 2 * 3000, 0.05
    assert abs(r.column("n_lost")[-1] - n * p) <= 4 * math.sqrt(n * p * (1 - p))


def test_with_the_controller_the_channel_energy_never_goes_below_its_rounding():
    """A network that makes the channel generate energy without the controller (jitter and loss
    with hold: E_channel goes below zero) keeps it >= -1e-12 J with the controller on, and the
    controller removed more energy than the network generated beyond the start's.

    Measured with the new generator (SplitMix64, `controllers.rng`) on 2026-12-19, seed 4:
    without the controller the channel goes down to -1.27 mJ (asserted: below -1 mJ, not
    rounding) and the network generates up to 4.18 mJ (asserted: more than 1 mJ); with it the
    channel never goes below its start, 1.57 mJ, and the controller removes 42.2 mJ (asserted:
    more than 1 mJ). (With random.Random's stream the channel went down to -5.3 mJ.)"""
    over = {"stop": 1.0, "jitter": 4e-3, "loss": 0.05, "seed": 4}
    _, off = run("fig13", over)
    _, on = run("fig13", {**over, "passivity": "on"})
    assert off.column("E_channel").min() < -1e-3          # the network alone generates energy
    assert off.column("E_generated").max() > 1e-3
    assert on.column("E_channel").min() >= -1e-12
    assert on.column("E_removed")[-1] > 1e-3


def test_network_monitors_are_recorded_per_direction_and_in_total():
    built, r = run("fig13", {"stop": 0.05, "loss": 0.1, "seed": 3})
    for m in ("E_removed", "E_generated", "n_lost"):
        assert np.array_equal(r.column(m), r.column(f"net_c1_c2.{m}") + r.column(f"net_c2_c1.{m}"))


@pytest.mark.parametrize("name, overrides, words", [
    ("fig8", {"passivity": "on"}, ["'passivity' = 'on'", "wave variables", "law (3)"]),
    ("reference-no-delay", {"loss": 0.1}, ["'loss' = 0.1", "no link", "T_d = 0 s"]),
    ("fig13", {"latency_added": 2}, ["'latency_added' = 2", "set by the wiring"]),
    ("fig13", {"T_d": 1e-4, "algorithm": "jacobi", "loss": 0.1},
     ["'T_d' = 0.0001 s", "at least 3 sample", "scheme adds 2"]),
    ("fig13", {"jitter": 1.5e-4}, ["'jitter'", "whole number of sample periods"]),
    ("fig13", {"loss_policy": "drop"}, ["'loss_policy'", "one of 'hold', 'zero'"]),
])
def test_bad_network_settings_are_refused_by_name(name, overrides, words):
    with pytest.raises((ParameterError, ConfigurationError)) as err:
        build(name, {"stop": 0.01, **overrides}, "inprocess")
    for w in words:
        assert w in str(err.value), str(err.value)


def test_a_delay_trace_file_is_read_and_a_bad_line_is_named(tmp_path):
    """A trace of per-packet delays (s): 6 ms everywhere equals the constant delay bit for bit;
    a line that is no whole number of samples is named with its number and value."""
    good = tmp_path / "trace.txt"
    good.write_text("# per-packet delays [s]\n" + "0.006\n" * 7)
    _, plain = run("fig13", {"stop": 0.05})
    _, traced = run("fig13", {"stop": 0.05, "delay_trace": str(good)})
    assert same(plain, traced)
    bad = tmp_path / "bad.txt"
    bad.write_text("0.006\n0.00615\n")
    with pytest.raises(ParameterError) as err:
        build("fig13", {"delay_trace": str(bad)}, "inprocess")
    assert "line 2" in str(err.value) and "0.00615" in str(err.value)
    with pytest.raises(ParameterError) as err:
        build("fig13", {"delay_trace": str(tmp_path / "missing.txt")}, "inprocess")
    assert "missing.txt" in str(err.value) and "cannot be read" in str(err.value)


def test_the_command_line_refuses_a_bad_trace_before_anything_runs(tmp_path):
    out = wavecosim("run", "fig13", "--set", f"delay_trace={tmp_path / 'none.txt'}", "--out",
                    tmp_path)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        f"wavecosim: error: network parameter 'delay_trace' = '{tmp_path / 'none.txt'}': cannot "
        "be read (No such file or directory)"]
    assert not list(tmp_path.glob("fig13*"))


def test_the_linearization_refuses_a_network_and_run_says_why_it_skipped_its_check(tmp_path):
    out = wavecosim("stability", "fig13", "--set", "loss=0.1")
    assert out.returncode == 2 and "linearization: the network (loss = 0.1)" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
    from wavecosim.cosim.app.studies.stability import start_check
    check = start_check("fig13", {"jitter": 3e-3}, limit=1500)
    assert check["checked"] is False and "the network (jitter = 0.003)" in check["skipped"]


# -- SSP export: this master and libcosim ----------------------------------------------------

NET = {"stop": 0.2, "jitter": 3e-3, "p_gb": 0.02, "p_bg": 0.3, "passivity": "on", "seed": 7}


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_an_exported_network_scenario_reimports_bit_for_bit(fmu_dir, tmp_path, scheme):
    """The package holds the two network.fmu instances (built for the target scheme) and no
    delay line; run by this master it equals the direct run with that scheme bit for bit."""
    from wavecosim.cosim.app.system.ssp_export import export_ssp
    from tests.cosim.test_ssp import run_package
    path = export_ssp("fig13", NET, tmp_path / "net.ssp", scheme=scheme, fmu_dir=fmu_dir)
    res = run_package(path)
    _, ref = run("fig13", {**NET, "algorithm": scheme})
    import zipfile
    ssd = zipfile.ZipFile(path).read("SystemStructure.ssd").decode()
    assert "resources/network.fmu" in ssd and "resources/delay.fmu" not in ssd
    assert res.status == ref.status == "complete" and len(res) == len(ref)
    for ours, theirs in [(f"plant.q[{i}]", f"q[{i}]") for i in (1, 2, 3)] + [
            ("c1.qv[1]", "qv[1]"), ("net_c1_c2.E_removed", "net_c1_c2.E_removed"),
            ("net_c2_c1.n_lost", "net_c2_c1.n_lost")]:
        assert np.array_equal(res.column(ours), ref.column(theirs)), ours


def test_libcosim_runs_the_network_as_this_master_runs_it_with_jacobi(fmu_dir, tmp_path):
    """libcosim on the exported Jacobi package (seeded jitter, bursty loss, the passivity
    controller) equals this master's Jacobi run: the packets lost per direction exactly, the
    energy removed, q_v and the tip to 1e-12 (libcosim steps in integer ns, so its h is 1e-4
    to within one ulp and the waves differ in the last bits)."""
    from wavecosim.cosim.app.system.ssp_export import export_ssp
    from tests.cosim.test_ssp import libcosim_run
    path = export_ssp("fig13", NET, tmp_path / "net.ssp", scheme="jacobi", fmu_dir=fmu_dir)
    sig = [("c1", "qv[1]"), ("plant", "x"), ("net_c1_c2", "n_lost"), ("net_c2_c1", "n_lost"),
           ("net_c1_c2", "E_removed"), ("net_c2_c1", "E_removed")]
    lib = libcosim_run(path, sig, stop=NET["stop"])
    _, ours = run("fig13", {**NET, "algorithm": "jacobi"})
    n = len(lib["plant.x"]) - 1
    assert n >= ours.steps - 1       # libcosim's samples: steps 0 .. n of our n_steps
    # libcosim step s: a sampled output of sample s-1 (our row s-1); the plant's state at t_s
    for name in ("net_c1_c2.n_lost", "net_c2_c1.n_lost"):          # the same draws
        assert np.array_equal(lib[name][1:n + 1], ours.column(name)[:n]), name
    for name in ("net_c1_c2.E_removed", "net_c2_c1.E_removed"):    # the same clipping
        assert np.max(np.abs(lib[name][1:n + 1] - ours.column(name)[:n])) < 1e-12, name
    assert ours.column("n_lost")[-1] > 10 and ours.column("E_removed")[-1] > 0
    assert np.max(np.abs(lib["c1.qv[1]"][1:n + 1] - ours.column("qv[1]")[:n])) < 1e-12
    r_d = ours.column("e_true.x")[0] + lib["plant.x"][0]
    assert np.max(np.abs((r_d - lib["plant.x"][:n]) - ours.column("e_true.x")[:n])) < 1e-12


# -- what the scenarios show ------------------------------------------------------------------

def test_the_congestion_diverges_without_the_controller_and_converges_with_it():
    """network-unstable-queue-V (README "Networks"), judged by the product's own verdict
    (`Built.metrics`: `run_verdict` with the scenario's settings, the last 2 s of 6 s judged).

    Without the controller the run is stopped as unstable (|e_true.y| past the 1 m limit, at
    1.53 s; asserted: before 2.5 s) while the network generates energy (1774 J; asserted: more
    than 500 J, the channel below -500 J). With it the run converges: over the last 2 s every
    tip error stays within 1e-8 m or rad of a constant (asserted: 1e-6, a hundredth of the
    verdict's tolerance 1e-4) and the joints are slower than 2.5e-7 rad/s (asserted: 1e-4,
    the tolerance 0.01 divided by 100); the channel energy never goes below zero (-3.6e-13 J,
    rounding: asserted >= -1e-9 J); the controller removes 0.15 J (asserted > 0.05 J); the arm
    rests 1.3 mm from the target in y (the position drift clipping leaves; asserted < 5 mm).
    The sawtooth has no jitter and no loss: it draws nothing from the generator, and these
    numbers are those of random.Random's time (re-measured on 2026-12-19 with SplitMix64:
    unchanged)."""
    runs = {}
    for pc in ("off", "on"):
        built, r = run(f"network-unstable-queue-V-pc-{pc}", {})
        runs[pc] = (built.metrics(r), r)
    (m_off, off), (m_on, on) = runs["off"], runs["on"]
    assert m_off["verdict"] == "diverged" and m_off["diverged_at"] < 2.5
    assert abs(off.column("e_true.y")[-1]) > 1.0 or abs(off.column("e_true.x")[-1]) > 1.0
    assert off.column("E_channel").min() < -500.0 and off.column("E_generated").max() > 500.0
    assert off.column("E_removed")[-1] == 0.0 and off.column("n_lost")[-1] == 0.0
    assert m_on["verdict"] == "converged", m_on["evidence"]
    assert max(m_on["evidence"]["error_spread"].values()) < 1e-6
    assert m_on["evidence"]["max_speed"] < 1e-4
    assert on.column("E_channel").min() >= -1e-9 and on.column("E_removed")[-1] > 0.05
    assert abs(on.column("e_true.y")[-1]) < 5e-3 and abs(on.column("e_true.x")[-1]) < 5e-3


def test_in_the_vertical_plane_the_controller_clips_the_gravity_wave_and_the_arm_drifts():
    """The same pair with gravity (g0 = 9.81, the paper's vertical plane): without the
    controller it diverges as well, but with it the arm does not come to rest: the wave that
    carries C#2's static gravity torque is cut whenever the queue fills (the receiver delivers
    it longer than the energy it has heard covers), so q_v drifts from q2 and the tip with it
    (48 mm in y at 6 s, 28 mm at 3 s, 6 mm/s; asserted: more than 10 mm at 3 s). Why the
    case is a horizontal (SCARA-like) arm."""
    built, r = run("network-unstable-queue-V-pc-on", {"g0": 9.81, "stop": 3.0,
                                                      "verdict_window": 1.0})
    m = built.metrics(r)
    assert m["verdict"] == "not-converged"
    assert abs(r.column("e_true.y")[-1]) > 0.01
    assert r.column("E_channel").min() >= -1e-9 and r.column("E_removed")[-1] > 0.1


def test_zero_on_loss_costs_the_static_torque_hold_keeps_it():
    """Section VI, 5 % loss: with hold the arm rests where it rests with a constant delay (the
    series spring's sag, 3.96 mm in y) to 0.1 mm; with zero each lost packet drops the wave that
    carries C#2's gravity torque, and the arm sags more than 20 mm (passive, but wrong).
    Measured with the new generator on 2026-12-19 (seed 0, at 2 s): hold 0.006 mm from the
    sag, zero 30.5 mm, the channel never below its start (1.57 mJ)."""
    _, plain = run("fig13", {"stop": 2.0})
    _, hold = run("network-VI-loss5-hold-pc-off", {"stop": 2.0})
    _, zero = run("network-VI-loss5-zero-pc-off", {"stop": 2.0})
    sag = plain.column("e_true.y")[-1]
    assert 3e-3 < sag < 5e-3
    assert abs(hold.column("e_true.y")[-1] - sag) < 1e-4
    assert zero.column("e_true.y")[-1] > 0.02
    assert zero.column("E_channel").min() >= -1e-12
