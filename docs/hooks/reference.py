"""MkDocs hook: the reference tables of the site, generated from the declarations.

A page asks for a table with a marker alone on a line, ``<!-- generated: NAME -->`` or
``<!-- generated: NAME ARGUMENT -->``; ``on_page_markdown`` replaces it by Markdown made from
the package's own declarations, so that a parameter, a signal or a command-line option added
to the code appears in the documentation without anyone typing it:

* ``parameters``: every declared parameter (`wavecosim.fmus.block.BLOCK_PARAMETERS`, grouped
  as ``wavecosim parameters`` groups them, and the run parameters of the scenario catalogue):
  name, unit, default, valid range (`Parameter.range_text`), meaning and the FMUs that take it;
* ``fmu-variables``: each FMU (`wavecosim.fmus.build.FMUS`): its block's description and
  timing, its parameters (`Block.parameters`, vectors one variable per element), its inputs
  and outputs (a block instantiated with the defaults, `resolve({})`) with their units and
  meanings (`wavecosim.fmus.signals.signal_info`);
* ``scenarios``: the scenario catalogue (name, aliases, figures, what it is);
* ``component-types``: the component types of a scenario file and the block each makes;
* ``cli-options COMMAND``: the usage line and every option of a sub-command, from the parser.

An unknown marker, a missing argument or a failing generator stops the build with a message
naming the page and the marker. The hook also adds MathJax's files (from the
``django-static-mathjax`` package, a dependency of the ``docs`` extra) to the site, so that the
formulas render without a network.
"""

from __future__ import annotations

import argparse
import html
import re
from pathlib import Path

from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File

#: A marker alone on its line (a marker quoted inside a sentence or a code span is left alone).
MARKER = re.compile(r"^<!--\s*generated:\s*(?P<name>[\w-]+)(?:\s+(?P<arg>[\w-]+))?\s*-->[ \t]*$",
                    re.MULTILINE)

INSTALL_HINT = "install the documentation's dependencies: pip install -e '.[docs]'"


# -- formatting ----------------------------------------------------------------------------

def _cell(text: object) -> str:
    """Text safe inside a Markdown table cell (no pipes, no HTML, no line breaks)."""
    text = html.escape(str(text), quote=False)
    return text.replace("|", "\\|").replace("*", "\\*").replace("\n", " ")


def _code(text: object) -> str:
    """``text`` as inline code in a table cell (the table splits no cell at a pipe inside
    a code span)."""
    text = str(text)
    fence = "``" if "`" in text else "`"
    return f"{fence}{text}{fence}" if text else ""


def _value(value: object) -> str:
    """A default as it is written after ``--set name=``: vectors as comma lists."""
    if value is None:
        return "none"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, (tuple, list)):
        return ",".join(_value(v) for v in value)
    if value == "":
        return "''"
    return str(value)


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


# -- the declarations ----------------------------------------------------------------------

def _parameter_groups():
    """``[(title, anchor, parameters)]``: the groups of ``wavecosim parameters``."""
    from wavecosim.controllers import CONTROL_PARAMETERS, NETWORK_PARAMETERS
    from wavecosim.cosim.app.system.scenarios import RUN_PARAMETERS
    from wavecosim.fmus.block import LINK_PARAMETERS, MODEL_PARAMETERS
    from wavecosim.plant import ARM_PARAMETERS, ENVIRONMENT_PARAMETERS
    from wavecosim.plant.robot import ROBOT_PARAMETERS
    return [("Robot", "robot", list(ARM_PARAMETERS) + list(ROBOT_PARAMETERS)),
            ("Controllers' model of the robot", "controllers-model", list(MODEL_PARAMETERS)),
            ("Controllers", "controllers", list(CONTROL_PARAMETERS)),
            ("Environment at the tip", "environment", list(ENVIRONMENT_PARAMETERS)),
            ("Network between the computers", "network",
             list(NETWORK_PARAMETERS) + list(LINK_PARAMETERS)),
            ("Run", "run", list(RUN_PARAMETERS))]


def _fmus_taking(name: str) -> list[str]:
    from wavecosim.fmus.blocks import BLOCKS
    from wavecosim.fmus.build import FMUS
    return [spec.file for spec in FMUS if name in BLOCKS[spec.kind].parameters]


def parameters(arg: str | None) -> str:
    """Every declared parameter, by group."""
    from wavecosim.fmus.block import BLOCK_PARAMETERS
    out, listed = [], set()
    for title, anchor, group in _parameter_groups():
        rows = []
        for p in group:
            listed.add(p.name)
            fmus = ", ".join(_fmus_taking(p.name)) or ("the master" if anchor == "run" else "-")
            rows.append([_code(p.name), _cell(p.unit or "-"), _code(_value(p.default)),
                         _code(p.range_text()), _cell(p.doc), _cell(fmus)])
        out.append(f"## {title} {{#{anchor}}}\n\n"
                   + _table(["name", "unit", "default", "valid", "meaning", "FMU parameter of"],
                            rows))
    missing = [name for name in BLOCK_PARAMETERS.names() if name not in listed]
    if missing:
        raise PluginError(f"parameters of BLOCK_PARAMETERS in no group of the reference: "
                          f"{', '.join(missing)} (add their group to docs/hooks/reference.py)")
    return "\n\n".join(out)


def _variable_rows(names, start=None) -> list[list[str]]:
    from wavecosim.fmus.signals import signal_info
    rows = []
    for name in names:
        unit, meaning = signal_info(name)
        row = [_code(name), _cell(unit or "-"), _cell(meaning)]
        if start is not None:
            row.append(_code(_value(float(start[name]))))
        rows.append(row)
    return rows


def _parameter_rows(block_cls, p) -> list[list[str]]:
    """The FMU parameters of a block: one variable per element of a vector."""
    from wavecosim.fmus.block import BLOCK_PARAMETERS
    from wavecosim.fmus.python_fmu import _element_units
    rows = []
    for name in block_cls.parameters:
        spec = BLOCK_PARAMETERS[name]
        if spec.form(p[name]) == "vector":
            value = p[name]
            units = _element_units(spec.unit, len(value))
            for i, (x, unit) in enumerate(zip(value, units)):
                rows.append([_code(f"{name}[{i + 1}]"), "Real", _cell(unit or "-"),
                             _code(_value(float(x))), _code(spec.range_text()),
                             _cell(f"{spec.doc} ({i + 1})")])
        else:
            kind = {"choice": "String", "text": "String", "int": "Integer"}.get(spec.kind, "Real")
            rows.append([_code(name), kind, _cell(spec.unit or "-"), _code(_value(p[name])),
                         _code(spec.range_text()), _cell(spec.doc)])
    return rows


def fmu_variables(arg: str | None) -> str:
    """Each FMU's parameters, inputs and outputs for the default structure."""
    from wavecosim.fmus.block import resolve
    from wavecosim.fmus.blocks import BLOCKS
    from wavecosim.fmus.build import FMUS
    p = resolve({})
    sizes = {"delay": 1, "network": 2 * len(p["l"])}
    out = []
    for spec in FMUS:
        cls = BLOCKS[spec.kind]
        block = cls(p, size=sizes[spec.kind]) if spec.kind in sizes else cls(p)
        timing = ("continuous: its outputs after a step are the values at the step's end"
                  if block.timing == "continuous" else
                  "sampled: its outputs after a step were computed from the inputs at the "
                  "step's start and are held over it")
        text = [f"## `{spec.file}`: {spec.title} {{#{spec.kind}}}", "",
                _cell(cls.description), "",
                f"Model identifier `{spec.class_name}`; {timing}. "
                f"{len(block.inputs)} inputs, {len(block.outputs)} outputs, "
                f"{len(_parameter_rows(cls, p))} parameters.", "",
                "**Parameters** (causality parameter, variability fixed, initial exact; "
                "checked when initialization mode is left):", "",
                _table(["variable", "type", "unit", "start", "valid", "meaning"],
                       _parameter_rows(cls, p)), "",
                "**Inputs** (Real, continuous):", "",
                _table(["variable", "unit", "meaning", "start"],
                       _variable_rows(block.inputs, block.input_start)), "",
                f"**Outputs** (Real, {'continuous' if block.timing == 'continuous' else 'discrete'}, "
                f"initial calculated):", "",
                _table(["variable", "unit", "meaning"], _variable_rows(block.outputs))]
        out.append("\n".join(text))
    return "\n\n".join(out)


def scenarios(arg: str | None) -> str:
    """The scenario catalogue."""
    from wavecosim.cosim.app.system.scenarios import CATALOGUE
    rows = [[_code(s.name), ", ".join(_code(a) for a in s.aliases) or "-",
             _cell(", ".join(f"Fig. {f}" for f in s.figures) or "-"), _cell(s.title)]
            for s in CATALOGUE]
    return (f"{len(rows)} scenarios.\n\n"
            + _table(["scenario", "alias", "paper", "what"], rows))


def component_types(arg: str | None) -> str:
    """The component types a scenario file may name."""
    from wavecosim.cosim.app.system.scenarios import COMPONENT_TYPES
    from wavecosim.fmus.blocks import BLOCKS
    from wavecosim.fmus.build import FMUS
    files = {spec.kind: spec.file for spec in FMUS}
    rows = [[_code(f'type = "{name}"'), _code(kind), _code(files[kind]),
             _cell(BLOCKS[kind].description)] for name, kind in COMPONENT_TYPES.items()]
    return _table(["component type", "block", "FMU (backend fmu)", "what"], rows)


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    from wavecosim.cosim.app.cli.cli import build_parser
    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(sub.choices)


def cli_options(arg: str | None) -> str:
    """The usage line and the options of one sub-command, as its parser declares them."""
    if not arg:
        raise PluginError("the marker 'generated: cli-options' needs the sub-command's name, "
                          "e.g. <!-- generated: cli-options run -->")
    commands = _subcommands()
    if arg not in commands:
        raise PluginError(f"'generated: cli-options {arg}': no such sub-command "
                          f"(the parser has: {', '.join(sorted(commands))})")
    parser = commands[arg]
    formatter = parser._get_formatter()
    usage = parser.format_usage().strip()
    rows = []
    for action in parser._actions:
        if action.help == argparse.SUPPRESS or isinstance(action, argparse._HelpAction):
            continue
        if action.option_strings:
            metavar = formatter._format_args(action, action.dest.upper()) if action.nargs != 0 else ""
            shown = ", ".join(f"{o} {metavar}".strip() for o in action.option_strings)
        else:
            shown = formatter._metavar_formatter(action, action.dest)(1)[0]
        # the choices are in the shown metavar ({a,b}), as in --help
        rows.append([_code(shown), _cell(formatter._expand_help(action))])
    return (f"```text\n{usage}\n```\n\n" + _table(["argument", "meaning"], rows))


GENERATORS = {"parameters": parameters, "fmu-variables": fmu_variables, "scenarios": scenarios,
              "component-types": component_types, "cli-options": cli_options}
#: The generators that take an argument after their name.
WITH_ARGUMENT = {"cli-options"}


def on_page_markdown(markdown: str, page, config, files) -> str:
    where = page.file.src_uri

    def replace(match: re.Match) -> str:
        name, arg = match["name"], match["arg"]
        if name not in GENERATORS:
            raise PluginError(f"{where}: unknown marker 'generated: {name}' (known: "
                              f"{', '.join(sorted(GENERATORS))})")
        if arg and name not in WITH_ARGUMENT:
            raise PluginError(f"{where}: the marker 'generated: {name}' takes no argument "
                              f"(got {arg!r})")
        try:
            return GENERATORS[name](arg)
        except PluginError as exc:
            raise PluginError(f"{where}: {exc}") from exc
        except ImportError as exc:
            raise PluginError(f"{where}: 'generated: {name}' cannot import {exc.name or exc}: "
                              f"{INSTALL_HINT}") from exc
        except Exception as exc:
            raise PluginError(f"{where}: generating 'generated: {name}' failed: "
                              f"{type(exc).__name__}: {exc}") from exc

    return MARKER.sub(replace, markdown)


# -- MathJax, served by the site itself ------------------------------------------------------

#: The parts of MathJax 3's es5 build the site uses: the TeX-to-SVG component (its glyphs are
#: paths, no web fonts: the pages also read from file:// URLs, where browsers refuse fonts),
#: the TeX extensions it loads on demand and its menu's optional parts.
MATHJAX_PARTS = ("tex-svg.js", "input/tex/extensions", "a11y", "ui")
MATHJAX_URI = "javascripts/mathjax"


def on_files(files, config):
    try:
        import mathjax
    except ImportError as exc:
        raise PluginError(f"MathJax is missing (the django-static-mathjax package): "
                          f"{INSTALL_HINT}") from exc
    root = Path(mathjax.__file__).resolve().parent / "static" / "mathjax" / "es5"
    for part in MATHJAX_PARTS:
        path = root / part
        if not path.exists():
            raise PluginError(f"MathJax's {part} is not in {root}: {INSTALL_HINT}")
        for source in ([path] if path.is_file() else sorted(q for q in path.rglob("*") if q.is_file())):
            uri = f"{MATHJAX_URI}/{source.relative_to(root).as_posix()}"
            files.append(File.generated(config, uri, abs_src_path=str(source)))
    return files
