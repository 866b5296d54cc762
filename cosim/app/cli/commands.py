"""The sub-commands that do not run scenarios: ``scenarios``, ``parameters``, ``build``,
``validate``, ``export-ssp``, ``stability``, ``bench`` and ``animate`` (each ``add_*`` registers
one on the parser of `cli`, each ``cmd_*`` carries it out and returns the exit status)."""

from __future__ import annotations

import sys
from pathlib import Path

from .options import add_bench_options, add_command, parse_overrides, positive

__all__ = ["add_scenarios", "add_parameters", "add_build", "add_validate", "add_export_ssp",
           "add_bench", "add_stability", "add_animate"]


def cmd_scenarios(args) -> int:
    from ..system.scenarios import CATALOGUE
    width = max(len(s.name) for s in CATALOGUE)
    for s in CATALOGUE:
        figs = ", ".join(f"Fig. {f}" for f in s.figures) or "-"
        alias = f" (alias {', '.join(s.aliases)})" if s.aliases else ""
        print(f"{s.name:{width}s}  {figs:16s} {s.title}{alias}")
    return 0


def add_scenarios(sub) -> None:
    add_command(sub, "scenarios", help="list the named scenarios and the figures they reproduce",
                description="List every scenario with the paper figure it reproduces.",
                examples=["wavecosim scenarios"]).set_defaults(func=cmd_scenarios)


def cmd_parameters(args) -> int:
    from ....controllers import NETWORK_PARAMETERS
    from ....fmus.block import LINK_PARAMETERS
    from ....plant import ENVIRONMENT_PARAMETERS
    from ....plant.robot import ROBOT_PARAMETERS
    from ..system.scenarios import ARM_PARAMETERS, CONTROL_PARAMETERS, MODEL_PARAMETERS, RUN_PARAMETERS
    for title, group in (("robot", list(ARM_PARAMETERS) + list(ROBOT_PARAMETERS)),
                         ("controllers' model of the robot",
                                                     MODEL_PARAMETERS),
                         ("controllers", CONTROL_PARAMETERS),
                         ("environment at the tip", ENVIRONMENT_PARAMETERS),
                         ("network between the computers", list(NETWORK_PARAMETERS)
                          + list(LINK_PARAMETERS)),
                         ("run", RUN_PARAMETERS)):
        print(f"[{title}]")
        for p in group:
            print("  " + p.describe())
    return 0


def add_parameters(sub) -> None:
    add_command(sub, "parameters", help="list every parameter: unit, meaning, default, range",
                description="List every declared parameter, usable with --set and in "
                            "scenario files.",
                examples=["wavecosim parameters"]).set_defaults(func=cmd_parameters)


def cmd_build(args) -> int:
    from ....controllers import joint_indices
    from ....fmus.build import build_fmus, managed_root, structure_dir
    from ...errors import ConfigurationError
    if args.pythonfmu_binary and args.flavour != "python":
        raise ConfigurationError("--pythonfmu-binary applies to --flavour python only (the "
                                 "compiled flavour's binary is the compiled model)")
    if args.robot:
        from ....fmus.build import spatial_joints
        from ....plant.robot import robot_info
        if args.c2_joints is None:
            raise ConfigurationError(
                f"--robot {args.robot}: give --c2-joints, the joints C#2 drives (names or "
                f"numbers from 1): the robot's joints are "
                f"{', '.join(robot_info({'robot': args.robot, 'tip': args.tip}).joint_names)}")
        names = [j.strip() for j in args.c2_joints.split(",") if j.strip()]
        joints = spatial_joints(args.robot, args.tip,
                                [int(j) if j.isdigit() else j for j in names])
        n = robot_info({"robot": args.robot, "tip": args.tip}).n
        joint_indices(joints, n)
        out = args.out or structure_dir(n, joints, root=managed_root(args.flavour),
                                        robot=args.robot, tip=args.tip)
        paths = build_fmus(out, c2_joints=joints, flavour=args.flavour,
                           pythonfmu_binary=args.pythonfmu_binary, robot=args.robot,
                           tip=args.tip)
    else:
        joints = [int(j) for j in (args.c2_joints or args.default_c2_joints).split(",")
                  if j.strip()]
        joint_indices(joints, args.links)           # refuses an impossible structure by name
        out = args.out or structure_dir(args.links, joints, root=managed_root(args.flavour))
        paths = build_fmus(out, n_links=args.links, c2_joints=joints, flavour=args.flavour,
                           pythonfmu_binary=args.pythonfmu_binary)
    if not args.quiet:
        for kind, path in paths.items():
            print(f"{kind:10s} {path}")
        print(f"built {len(paths)} FMUs in {Path(out).resolve()}")
    return 0


def add_build(sub) -> None:
    from ....controllers import CONTROL_PARAMETERS
    from ....fmus.build import FLAVOURS, managed_root
    from .options import add_old_flavour_spellings
    from ....plant import ARM_PARAMETERS
    bu = add_command(
        sub, "build", help="build the FMUs (plant, C#1, C#2, wave port, law (3), delay line, environment, "
             "network)",
        description="Build every FMU (FMI 2.0 co-simulation) into DIR. On linux64 they run in "
                    "any FMI host (a Python host's interpreter, else an embedded libpython >= "
                    "3.11); on other platforms in a Python host. The core travels inside each FMU.",
        examples=["wavecosim build",
                  "wavecosim build --flavour compiled --out fmus-compiled",
                  "wavecosim build --links 4 --c2-joints 1,2 --out fmus4",
                  "wavecosim build --robot mobile-manipulator --c2-joints "
                  "base_x,base_y,base_yaw --flavour compiled --out fmus-mm"])
    links = len(ARM_PARAMETERS["l"].default)
    joints = ",".join(map(str, CONTROL_PARAMETERS["c2_joints"].default))
    bu.add_argument("--out", default=None,
                    help="output folder (default: the folder the runs use for that flavour: "
                         + ", ".join(f"{managed_root(f).as_posix()} for {f}" for f in FLAVOURS)
                         + "; with another structure the same with -<links>links-c2_<joints>)")
    bu.add_argument("--links", type=int, default=links,
                    help=f"number of links of the arm, fixed in the FMUs (default {links})")
    bu.add_argument("--c2-joints", default=None, metavar="J[,J...]",
                    help=f"joints driven by C#2, 1 = base, fixed in the FMUs (default {joints}; "
                         f"a spatial robot's: joint names or numbers, required)")
    bu.set_defaults(default_c2_joints=joints)
    bu.add_argument("--robot", default="", metavar="NAME|FILE",
                    help="build the FMUs of a spatial robot: a built-in one (mobile-manipulator, "
                         "upper-body, arm7) or an MJCF (.xml) / URDF (.urdf) file; they carry "
                         "its compiled model (the compiled flavour: linux64 only, with "
                         "MuJoCo's library)")
    bu.add_argument("--tip", default="tip", metavar="FRAME",
                    help="a spatial robot's task frame (a site, body or link; default tip)")
    bu.add_argument("--flavour", choices=FLAVOURS, default="python",
                    help="'python': the Python core (carried in the FMU) behind wavecosim's FMI "
                         "shell, compiled now for linux64 (needs gcc and the Python headers; "
                         "failures return fmi2Error), pythonfmu's binary for other platforms; "
                         "'compiled': the equations in C, no Python at run time (linux64, and "
                         "win64 with MinGW-w64; needs gcc) (default python)")
    bu.add_argument("--pythonfmu-binary", action="store_true",
                    help="python flavour: keep pythonfmu's generic linux64 binary (no C "
                         "compiler needed; failures return fmi2Discard or fmi2Fatal)")
    add_old_flavour_spellings(bu)
    bu.add_argument("--quiet", action="store_true", help="print nothing but errors")
    bu.set_defaults(func=cmd_build)


def _check_is_fmu(path: Path) -> None:
    """ConfigurationError naming ``path`` unless it is a zip archive with a model description."""
    from ...archive import check_archive
    from ...errors import ConfigurationError
    members = check_archive(path, "FMU")
    if "modelDescription.xml" not in members:
        raise ConfigurationError(f"{str(path)!r} is not an FMU: the archive has no "
                                 f"modelDescription.xml at its root")


def cmd_validate(args) -> int:
    from fmpy.validation import validate_fmu

    from ....fmus.build import DEFAULT_DIR, FLAVOURS, fmu_paths, managed_root
    # by default the managed folders `wavecosim build` writes to (both flavours' that exist)
    folders = ([args.fmus] if args.fmus else
               [d for d in (managed_root(f) for f in FLAVOURS) if d.is_dir()] or [DEFAULT_DIR])
    files = [Path(f) for f in args.fmu] or [p for d in folders for p in fmu_paths(d).values()]
    for f in files:                 # bad input first, before any verdict is printed
        if f.is_file():
            _check_is_fmu(f)
    problems = 0
    for f in files:
        if not f.is_file():
            print(f"{f}: not found (build the FMUs with `wavecosim build`)", file=sys.stderr)
            problems += 1
            continue
        found = validate_fmu(str(f))
        problems += len(found)
        for p in found:
            print(f"{f}: {p}", file=sys.stderr)
        if not found and not args.quiet:
            print(f"{f}: valid")
    return min(problems, 100)


def add_validate(sub) -> None:
    from ....fmus.build import FLAVOURS, managed_root
    val = add_command(
        sub, "validate", help="validate built FMUs (fmpy); exit status = number of problems",
        description="Validate FMUs with fmpy's validator and list every problem; the exit "
                    "status is the number of problems found (0: all valid), 2 for a file that "
                    "is not an FMU.",
        examples=["wavecosim validate", "wavecosim validate build/fmus/c1.fmu"])
    val.add_argument("fmu", nargs="*",
                     help="FMU files (default: every FMU in the folders `wavecosim build` "
                          "writes to by default, " + " and ".join(
                              managed_root(f).as_posix() for f in FLAVOURS) + ", those that "
                          "exist)")
    val.add_argument("--fmus", metavar="DIR", default=None, help="folder of the FMUs")
    val.add_argument("--quiet", action="store_true", help="print only problems")
    val.set_defaults(func=cmd_validate)


def cmd_export_ssp(args) -> int:
    from .options import fmu_source
    from ..system.ssp_export import export_scenario_file, export_ssp
    target = args.scenario
    overrides = parse_overrides(args.set)
    if target.endswith(".toml"):          # a scenario file: its system, or its base scenario
        out = Path(args.out) if args.out else Path(f"{Path(target).stem}.ssp")
        path = export_scenario_file(target, overrides, out, scheme=args.scheme,
                                    fmu_dir=fmu_source(args))
    else:
        out = Path(args.out) if args.out else Path(f"{target}.ssp")
        path = export_ssp(target, overrides, out, scheme=args.scheme, fmu_dir=fmu_source(args))
    if not args.quiet:
        print(f"wrote {path} (stepping scheme {args.scheme}; run it with "
              f"`wavecosim run {path}`, libcosim or fmpy.ssp)")
    return 0


def add_export_ssp(sub) -> None:
    from ..system.scenarios import RUN_PARAMETERS
    from .options import add_flavour_option
    ex = add_command(
        sub, "export-ssp",
        help="write a scenario or a scenario file as an SSP 1.0 package (delays through "
             "delay-line FMUs)",
        description="Write a scenario, or a scenario file (.toml), as an SSP 1.0 package: "
                    "SystemStructure.ssd, the FMUs under resources/, parameter values bound in "
                    "the SSD, the OSP fixed-step annotation, documentation/index.html. Every "
                    "delayed connection goes through a delay-line FMU, shortened by what the "
                    "target stepping scheme adds (jacobi: libcosim, fmpy.ssp; gauss-seidel: "
                    "this master). A scenario file written out component by component may "
                    "name FMUs (FMI 2.0 or 3.0) with variables of any type: each connector and "
                    "parameter value is written with its SSP 1.0 type; a delayed connection "
                    "must carry Real values.",
        examples=["wavecosim export-ssp fig13 --out fig13.ssp",
                  "wavecosim export-ssp fig13 --scheme gauss-seidel --set T_d=0.02",
                  "wavecosim export-ssp my-system.toml --out my-system.ssp"])
    ex.add_argument("scenario", help="scenario name or alias, or a scenario file (.toml)")
    ex.add_argument("--out", default=None,
                    help="the .ssp file (default: <scenario>.ssp, or <file stem>.ssp)")
    ex.add_argument("--scheme", choices=RUN_PARAMETERS["algorithm"].choices, default="jacobi",
                    help="stepping scheme of the engine it is meant for (default: jacobi, as "
                         "libcosim and fmpy.ssp step)")
    ex.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a parameter")
    ex.add_argument("--fmus", metavar="DIR", default=None, help="folder of the built FMUs")
    add_flavour_option(ex, "the package carries")
    ex.add_argument("--quiet", action="store_true", help="print nothing but errors")
    ex.set_defaults(func=cmd_export_ssp)


def cmd_bench(args) -> int:
    from ..bench.bench import run_from_args
    return run_from_args(args)


def add_bench(sub) -> None:
    be = add_command(
        sub, "bench",
        help="benchmark this master against libcosim, fmpy.ssp and the raw FMI floor",
        description="Time the Section VI scenario (2 s simulated, every output recorded) with "
                    "this master (FMUs, in-process), libcosim and fmpy.ssp on the exported SSP, "
                    "and a bare loop of the raw FMI calls, each run in its own process, "
                    "interleaved; check the results agree; print and write the table.",
        examples=["wavecosim bench --repeat 3 --out bench.json"])
    add_bench_options(be)
    be.set_defaults(func=cmd_bench)


def cmd_stability(args) -> int:
    import json

    from ...errors import ConfigurationError
    from ...files import atomic_write
    from ...linearize import LinearizationError
    from ...result import strict_json
    from ..system.scenarios import find_scenario
    from ..studies.stability import AT, file_linearization, scenario_linearization
    overrides = parse_overrides(args.set)

    def _linearized(args, linearize):
        # no rest state found (LinearizationError): one line, exit status 1 (--debug: raised)
        try:
            return linearize()
        except LinearizationError as exc:
            if getattr(args, "debug", False):
                raise
            print(f"wavecosim: error: {exc}", file=sys.stderr)
            return None
    if args.scenario.endswith(".toml"):      # a scenario file: its system, or its base scenario
        from ..studies.stability import load_system_file
        loaded = load_system_file(args.scenario, overrides, backend=args.backend,
                                  fmu_dir=args.fmus)
        system_file = loaded.system is not None
        name = Path(args.scenario).stem
        at = "start" if system_file else (args.at or AT[0])
        lin = _linearized(args, lambda: file_linearization(
            args.scenario, overrides, at=args.at, settle=args.settle, backend=args.backend,
            fmu_dir=args.fmus))
        if lin is None:
            return 1
        report = {"scenario": name, "file": str(args.scenario), "at": at,
                  "settle": args.settle, "backend": args.backend, "overrides": overrides,
                  "method": "identified" if lin.identified else "exact",
                  **lin.as_dict(args.eigenvalues)}
        where = (f"nearest its state after {args.settle:g} s" if args.settle else
                 "nearest its start") if system_file else f"at the {at}"
    else:
        if args.settle:
            raise ConfigurationError("--settle applies to a scenario file written out "
                                     "component by component: a named scenario finds its "
                                     "rest state itself (--at target or start)")
        scenario = find_scenario(args.scenario)
        name, at = scenario.name, args.at or AT[0]
        lin = _linearized(args, lambda: scenario_linearization(
            scenario, overrides, at=at, backend=args.backend, fmu_dir=args.fmus))
        if lin is None:
            return 1
        report = {"scenario": scenario.name, "at": at, "backend": args.backend,
                  "overrides": overrides, **lin.as_dict(args.eigenvalues)}
        where = f"at the {at}"
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        atomic_write(out / f"{name}.stability.json",
                     lambda f: f.write(json.dumps(strict_json(report), indent=1) + "\n"))
    if args.json:
        print(json.dumps(strict_json(report), indent=1))
    else:
        print(f"{name}, linearized at the rest state {where} "
              f"({lin.size} states, h = {lin.step:g} s): {lin.verdict}\n"
              f"  spectral radius {lin.rho:.12g}"
              + (f" ({lin.neutral_modes} neutral mode(s), |lambda| = 1, set aside; of the "
                 f"others: {lin.rho_modes:.12g})"
                 if lin.neutral_modes else "")
              + f"\n  growth rate {lin.growth_rate:.6g} 1/s, dominant frequency "
              f"{lin.frequency:.6g} Hz")
        if args.eigenvalues:
            for z in lin.eigenvalues:
                print(f"  {z.real:+.12f} {z.imag:+.12f}j  |{abs(z):.12f}|")
        for m in lin.identified:
            print(f"  identified (its state is not readable): {m['component']} "
                  f"({m['source']}): order {m['order']} from {m['markov_steps']} steps of "
                  f"impulse responses, Markov parameters fitted to {m['markov_residual']:.1g}, "
                  f"at rest after {m['iterations']} identification(s); held fixed: "
                  f"{len(m['held_fixed'])} variables of other types")
    return 0


def add_stability(sub) -> None:
    from .options import add_run_options
    from ..studies.stability import AT
    st = add_command(
        sub, "stability",
        help="linearize a scenario or a scenario file about its rest state: spectral radius, "
             "growth rate, verdict",
        description="Find the scenario's rest state at the target (or at the start) by Newton on "
                    "one macro step, linearize the step about it (every component's state and "
                    "every delay line), and print the spectral radius, the growth rate "
                    "ln(rho)/h and the dominant frequency, and the verdict. Neutral modes "
                    "(|lambda| = 1 to 1e-7: a family of rest states, such as the position drift "
                    "a wave channel leaves free) are set aside for the verdict. A scenario file "
                    "(.toml) written out component by component, any FMI 2.0 or 3.0 FMUs among "
                    "its components, is linearized about the rest state nearest its start (or "
                    "its state after --settle SECONDS); a component whose state the master "
                    "cannot read (a serialized FMU state that is not JSON) is identified from "
                    "its impulse responses, one that cannot get and set its state is refused. "
                    "Entries of other types than Real are held fixed.",
        examples=["wavecosim stability fig8", "wavecosim stability fig13 --set T_d=0.02 --json",
                  "wavecosim stability fig9 --set M_v=0.001 --eigenvalues",
                  "wavecosim stability my-loop.toml --set g=-5 --eigenvalues"])
    st.add_argument("scenario", help="scenario name or alias, or a .toml scenario file")
    st.add_argument("--at", choices=AT, default=None,
                    help="the rest state at the target (default) or at the start; a scenario "
                         "file written out component by component: the start only")
    st.add_argument("--settle", type=float, default=0.0, metavar="SECONDS",
                    help="a scenario file written out component by component: look for the "
                         "rest state from its state after SECONDS of its own run (default 0: "
                         "from its start)")
    st.add_argument("--json", action="store_true", help="print the numbers as JSON")
    st.add_argument("--eigenvalues", action="store_true", help="also the largest eigenvalues")
    st.add_argument("--out", default=None, metavar="DIR",
                    help="also write DIR/<scenario>.stability.json")
    add_run_options(st, "override a parameter, e.g. --set T_d=0.004")
    st.set_defaults(func=cmd_stability)


def cmd_animate(args) -> int:
    from ...errors import ConfigurationError
    from ..report.animate import loaded_motion, write_html
    from ..report.animate_video import VIDEO_FORMATS, write_video
    from ..report.arm_motion import DEFAULT_FRAMES, read_result
    if bool(args.result) == bool(args.compare):
        raise ConfigurationError("animate takes one result file, or --compare A.csv B.csv")
    sources = [Path(f) for f in (args.compare or [args.result])]
    out = Path(args.out) if args.out else sources[0].with_name(
        "-vs-".join(f.stem for f in sources) + ".gif")
    suffix = out.suffix.lower()
    if suffix not in (*VIDEO_FORMATS, ".html"):
        raise ConfigurationError(f"{out}: unknown format {suffix or '(none)'!r}, expected "
                                 f"{', '.join(VIDEO_FORMATS)} or .html")
    lengths = ([float(x) for x in args.lengths.split(",") if x.strip()] if args.lengths
               else None)
    from ..report.spatial_report import read_spatial
    spatial = [read_spatial(f) for f in sources]
    if any(spatial):
        if not all(spatial):
            raise ConfigurationError("animate --compare: both results must be of the planar arm "
                                     "or both of spatial robots")
        return _animate_spatial(args, sources, spatial, out, suffix)
    loaded = [read_result(f) for f in sources]
    every = None if suffix == ".html" else args.speed / args.fps
    if every is None and len(sources) > 1:      # runs side by side share their frame times
        span = max((c["time"][-1] - c["time"][0] for c, _ in loaded if len(c["time"])),
                   default=0.0)
        every = float(f"{span / DEFAULT_FRAMES:.1e}") or None     # 2 digits: 5 ms, not 4.9997
    motions = [loaded_motion(f, c, meta, lengths=lengths, every=every)
               for f, (c, meta) in zip(sources, loaded)]
    out.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".html":
        write_html(motions, out, title=" vs ".join(f.stem for f in sources), speed=args.speed)
        detail = f"{sum(len(m.time) for m in motions)} frames in all"
    else:
        _, frames = write_video(motions, out, fps=args.fps, speed=args.speed)
        detail = f"{frames} frames at {args.fps} fps, {args.speed:g} simulated s per s"
    if not args.quiet:
        print(f"wrote {out} ({detail})")
    return 0


def _animate_spatial(args, sources, spatial, out: Path, suffix: str) -> int:
    """`animate` of spatial robots' results: the 3-D player (HTML) or its video."""
    from ..report.robot3d import write_robot_motion_html
    from ..report.robot3d_video import write_robot_video
    from ..report.spatial_report import spatial_motion, spatial_walls
    if args.lengths:
        from ...errors import ConfigurationError
        raise ConfigurationError("--lengths is the planar arm's: a spatial robot's geometry is "
                                 "its model file's")
    motions = [spatial_motion(result, meta["parameters"], title=f.stem)
               for f, (result, meta) in zip(sources, spatial)]
    walls = spatial_walls(spatial[0][1].get("environment"))
    out.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".html":
        write_robot_motion_html(out, motions, walls, title=" vs ".join(f.stem for f in sources))
        detail = f"{sum(len(m.time) for m in motions)} samples"
    else:
        _, frames = write_robot_video(out, motions, walls, fps=args.fps, speed=args.speed)
        detail = f"{frames} frames at {args.fps} fps, {args.speed:g} simulated s per s"
    if not args.quiet:
        print(f"wrote {out} ({detail})")
    return 0


def add_animate(sub) -> None:
    an = add_command(
        sub, "animate", help="animate the arm of a result file: GIF, MP4 or HTML",
        description="Draw the arm from a result file's joint angles (q[i], with or without a "
                    "component prefix): links, joints, the tip's path, the target pose, and "
                    "for wave-variable runs the arm C#1 believes in (q_v in place of q2). "
                    "Link lengths, verdict and environment come from the JSON beside the CSV "
                    "(the default robot without one). GIF through matplotlib's Pillow writer, "
                    "MP4 through ffmpeg (where it is installed), HTML with play/pause, a time "
                    "slider and a speed control.",
        examples=["wavecosim animate out/fig8.csv --speed 0.1",
                  "wavecosim animate out/fig13.csv --out fig13.html",
                  "wavecosim animate --compare out/fig8.csv out/fig13.csv --out cmp.gif"])
    an.add_argument("result", nargs="?", help="a result CSV (DIR/<name>.csv of `run`)")
    an.add_argument("--compare", nargs=2, metavar=("A.csv", "B.csv"),
                    help="two results side by side, in step, at the same scale")
    an.add_argument("--out", default=None, metavar="FILE.gif|.mp4|.html",
                    help="the file to write (default: <result>.gif beside the result, "
                         "<A>-vs-<B>.gif with --compare)")
    an.add_argument("--fps", type=positive(int, "a whole number"), default=20,
                    help="frames per second of a GIF or MP4 (default 20)")
    an.add_argument("--speed", type=positive(float, "a number"), default=0.25,
                    help="simulated seconds per second (default 0.25; in HTML the start value "
                         "of the speed control)")
    an.add_argument("--lengths", metavar="L1,L2,...", default=None,
                    help="link lengths [m] when the result has no JSON naming them")
    an.add_argument("--quiet", action="store_true", help="print nothing but errors")
    an.set_defaults(func=cmd_animate)
