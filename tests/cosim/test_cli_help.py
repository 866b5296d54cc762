"""``wavecosim COMMAND --help`` for every sub-command the parser declares (so a new one is
covered without touching this file): exit 0, every option and choice the parser knows is in
the text a user reads, each with a line of help, examples, and no issue numbers (the help is
for users, the project's issue tracker is not theirs)."""

from __future__ import annotations

import argparse
import re

import pytest

from wavecosim.cosim.app.cli.cli import build_parser, main

#: "issue 18", "issues 16, 17", "#26" (not "C#1", a computer of the paper).
ISSUE = re.compile(r"\bissues?\s*#?\d+|(?<![A-Za-z0-9])#\d+", re.IGNORECASE)


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(sub.choices)


SUBCOMMANDS = _subcommands()


def _help(capsys, argv) -> str:
    with pytest.raises(SystemExit) as exit_:
        main([*argv, "--help"])
    out = capsys.readouterr()
    assert exit_.value.code == 0 and out.err == "", out.err
    return out.out


def test_the_parser_declares_the_documented_subcommands():
    """The sub-commands the README's "Using it" and "Two commands" name are all declared (the
    parametrized test below then covers whatever else is)."""
    assert set(SUBCOMMANDS) >= {"scenarios", "parameters", "run", "build", "validate",
                                "stability", "animate", "reproduce", "export-ssp", "sweep",
                                "critical-delay", "bench"}


def test_top_level_help_lists_every_subcommand(capsys):
    """``wavecosim --help``: exit 0, each sub-command named with its one-line help, no issue
    number."""
    text = _help(capsys, [])
    for name, parser in SUBCOMMANDS.items():
        assert re.search(rf"^    {re.escape(name)}\b", text, re.M), name
    assert not ISSUE.search(text), ISSUE.search(text)


@pytest.mark.parametrize("name", sorted(SUBCOMMANDS))
def test_help_of_every_subcommand_shows_each_declared_option(capsys, name):
    """``wavecosim NAME --help``: exit 0 (nothing on stderr); every option string of every
    argument the parser declares appears as a whole word, and so does every positional
    argument's name and every choice of an option with choices; each argument has a help
    text of its own; there are examples; and no issue number appears anywhere."""
    text = _help(capsys, [name])
    parser = SUBCOMMANDS[name]
    assert text.startswith(f"usage: {parser.prog}")
    for action in parser._actions:
        if action.help == argparse.SUPPRESS:
            continue
        assert action.help and action.help.strip(), (name, action.dest)
        if action.option_strings:
            for option in action.option_strings:
                assert re.search(rf"(?<![\w-]){re.escape(option)}(?![\w-])", text), option
        else:
            shown = action.metavar or action.dest
            shown = " ".join(shown) if isinstance(shown, tuple) else shown
            assert re.search(rf"\b{re.escape(shown)}\b", text), shown
        for choice in action.choices or ():
            assert str(choice) in text, (action.dest, choice)
    assert re.search(r"^examples?:\n  wavecosim ", text, re.M)
    assert not ISSUE.search(text), ISSUE.search(text)


@pytest.mark.parametrize("argv, new", [
    (["build", "--native"], "--native is now spelled --flavour compiled"),
    (["build", "--shell", "native"], "--shell native is now spelled --flavour python"),
    (["build", "--shell", "pythonfmu"],
     "--shell pythonfmu is now spelled --flavour python --pythonfmu-binary"),
    (["build", "--shell", "compiled"], "--shell compiled is now spelled --flavour compiled"),
    (["run", "fig13", "--native"], "--native is now spelled --flavour compiled"),
])
def test_old_flavour_spellings_are_refused_with_the_new_name(capsys, argv, new):
    """The flavours are `python` and `compiled`: the old spellings (`--native`, `--shell
    native|pythonfmu|compiled`) exit 2 with the new spelling in the message, and no word
    "native" names a flavour in any command's help."""
    with pytest.raises(SystemExit) as stop:
        build_parser().parse_args(argv)
    assert stop.value.code == 2
    assert new in capsys.readouterr().err


@pytest.mark.parametrize("name", ["build", "run", "reproduce", "sweep", "critical-delay",
                                  "stability", "export-ssp", "bench"])
def test_flavour_option_names_python_and_compiled(capsys, name):
    """Each command that builds or uses FMUs takes --flavour {python,compiled}; its help never
    says "native" (counted: zero occurrences)."""
    text = _help(capsys, [name])
    assert "--flavour {python,compiled}" in text
    assert text.lower().count("native") == 0
