"""The documentation as a user reads it: the site builds with every warning an error (a broken
link or anchor, a page missing from the navigation, an unknown marker of the reference hook),
its generated reference lists every declared parameter, the README stays short, and nothing a
user reads cites the project's issue tracker or a path outside the repository.

The site needs mkdocs, mkdocs-material and django-static-mathjax, which the ``test`` extra
installs (as the ``docs`` extra does): a missing one fails the build test, naming the install
command (never a skip: the README's test command installs them).
"""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from wavecosim.fmus.block import BLOCK_PARAMETERS

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README = ROOT / "README.md"
INSTALL = "pip install -e '.[test]'"

#: "issue 18", "issues 16, 17", "#26" (not "C#1", a computer of the paper).
ISSUE = re.compile(r"\bissues?\s*#?\d+|(?<![A-Za-z0-9])#\d+", re.IGNORECASE)
#: Paths outside the repository: the steering folder beside the checkout, the machine's work tree.
OUTSIDE = ("../shared", "/work/")
#: The import name of every distribution of the docs extra.
DOCS_MODULES = {"mkdocs": "mkdocs", "material": "mkdocs-material",
                "mathjax": "django-static-mathjax"}


def _require_docs_dependencies() -> None:
    missing = [dist for module, dist in DOCS_MODULES.items()
               if importlib.util.find_spec(module) is None]
    if not missing:
        return
    pytest.fail(f"the documentation's dependencies are not installed ({', '.join(missing)}): "
                f"{INSTALL}")


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The site built from this checkout with ``mkdocs build --strict`` into a folder of the
    test's own (nothing is written into the checkout: no site/, no bytecode)."""
    _require_docs_dependencies()
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1", "NO_MKDOCS_2_WARNING": "1"}
    build = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir",
                            str(out)], cwd=ROOT, env=env, capture_output=True, text=True,
                           timeout=600)   # a guard against a hang only
    assert build.returncode == 0, build.stderr[-4000:]
    return out


def test_the_site_builds_strictly_with_every_page(site):
    """``mkdocs build --strict`` exits 0 (no broken link, anchor or page left out of the
    navigation), every Markdown page of docs/ became a page, and no marker of the reference
    hook is left unreplaced."""
    pages = sorted(p.relative_to(DOCS).with_suffix("") for p in DOCS.rglob("*.md"))
    assert len(pages) >= 20
    for page in pages:
        html = site / ("index.html" if page.name == "index" else page / "index.html")
        assert html.is_file(), page
        assert "generated:" not in html.read_text(encoding="utf-8"), page


def test_the_parameter_reference_lists_every_declared_parameter(site):
    """The generated parameter page has a table row for every parameter of BLOCK_PARAMETERS
    (the number found equals the number declared), and the FMU page every FMU."""
    html = (site / "reference" / "parameters" / "index.html").read_text(encoding="utf-8")
    rows = set(re.findall(r"<tr>\s*<td><code>([^<]+)</code></td>", html))
    declared = BLOCK_PARAMETERS.names()
    found = [name for name in declared if name in rows]
    assert len(found) == len(declared), sorted(set(declared) - set(found))
    fmus = (site / "reference" / "fmus" / "index.html").read_text(encoding="utf-8")
    for kind in ("plant", "c1", "c2", "wave_port", "reference", "delay", "environment", "network"):
        assert f"<code>{kind}.fmu</code>" in fmus, kind


def test_the_mathematics_page_carries_its_formulas_and_mathjax(site):
    """The formulas reach the page as arithmatex blocks, and MathJax is served by the site
    itself (no network needed to read them)."""
    html = (site / "mathematics" / "index.html").read_text(encoding="utf-8")
    assert html.count('class="arithmatex"') > 50
    assert "javascripts/mathjax/tex-svg.js" in html
    assert (site / "javascripts" / "mathjax" / "tex-svg.js").is_file()


def test_the_readme_is_short_and_cites_no_issue_and_no_outside_path():
    """At most 220 lines; no issue number ("issue 18", "#26"); no path outside the repository;
    the two commands and the sub-command list of a newcomer are still there."""
    text = README.read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 220
    assert not ISSUE.search(text), ISSUE.search(text)
    for path in OUTSIDE:
        assert path not in text, path
    assert "## Two commands" in text and "## Using it" in text


def test_no_documentation_page_cites_an_issue_or_an_outside_path():
    """No page under docs/ names an issue number or a path outside the repository (the site is
    for users; the issue tracker and the steering folder are not theirs)."""
    wrong = []
    for page in sorted(DOCS.rglob("*.md")):
        text = page.read_text(encoding="utf-8")
        match = ISSUE.search(text)
        if match:
            wrong.append(f"{page.relative_to(ROOT)}: {match.group(0)!r}")
        wrong += [f"{page.relative_to(ROOT)}: {path!r}" for path in OUTSIDE if path in text]
    assert wrong == []
