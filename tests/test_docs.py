"""The documentation builds with ``mkdocs build --strict``, and says what it must.

Strict mode turns every warning into a failure: a broken link, a page missing from the
navigation, a cross-reference to a function that does not exist.  The second test shows
that a broken reference does fail the build, so the first one can fail.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from pedi_opt.problem import KickProblem

ROOT = Path(__file__).resolve().parents[1]


def _build(config: Path, site: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(config), "-d", str(site)],
                          cwd=config.parent, capture_output=True, text=True, timeout=600,
                          env={**__import__("os").environ, "NO_MKDOCS_2_WARNING": "1"})


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The documentation built from the repository (strict)."""
    out = tmp_path_factory.mktemp("site")
    r = _build(ROOT / "mkdocs.yml", out)
    assert r.returncode == 0, r.stderr[-4000:]
    return out


def _schema_paths(schema: dict) -> set[str]:
    """Dotted field paths of a problem file, from pydantic's JSON schema (not the docs hook's code)."""
    defs = schema.get("$defs", {})

    def resolve(node):
        if "$ref" in node:
            return defs[node["$ref"].split("/")[-1]]
        for key in ("anyOf", "allOf"):
            for alt in node.get(key, []):
                r = resolve(alt)
                if "properties" in r:
                    return r
        return node

    out = set()

    def walk(node, prefix):
        for name, sub in resolve(node).get("properties", {}).items():
            out.add(prefix + name)
            walk(sub, prefix + name + ".")

    walk(schema, "")
    return out


def test_every_problem_field_in_the_reference(site):
    """Each field of the problem schema, nested ones included, has its row in the reference page."""
    text = (site / "problem_reference" / "index.html").read_text()
    fields = _schema_paths(KickProblem.model_json_schema())
    assert {"ball.radius", "goal.approach_angle", "motion.kick_duration.min", "solver.ipopt"} <= fields
    missing = sorted(f for f in fields if f"<code>{f}</code>" not in text)
    assert not missing, missing


def test_theory_maps_equations_1_to_33(site):
    """The theory page has a table row for every equation 1-33, each naming the code that implements it."""
    md = (ROOT / "docs" / "theory.md").read_text()
    rows = {int(m.group(1)): m.group(0) for m in re.finditer(r"^\| (\d+) \|.*$", md, re.M)}
    assert sorted(rows) == list(range(1, 34))
    for n, row in rows.items():
        implemented_by = row.split("|")[3]
        assert "pedi_opt." in implemented_by or "not coded" in implemented_by, n
    html = (site / "theory" / "index.html").read_text()
    assert html.count('href="../api/#pedi_opt.') >= 33  # cross-references resolved into the API page


def test_api_reference_generated(site):
    """The API page is rendered from the docstrings (a signature and a docstring sentence appear)."""
    html = (site / "api" / "index.html").read_text()
    assert 'id="pedi_opt.ball.ballistics.launch_velocity"' in html
    assert "rewritten with the horizontal distance" in html  # from launch_velocity's docstring


def test_broken_reference_fails_the_strict_build(tmp_path):
    """A cross-reference to a function that does not exist stops the build."""
    shutil.copytree(ROOT / "docs", tmp_path / "docs")
    cfg = (ROOT / "mkdocs.yml").read_text().replace("paths: [.]", f"paths: [{ROOT}]")
    (tmp_path / "mkdocs.yml").write_text(cfg)
    with (tmp_path / "docs" / "theory.md").open("a") as f:
        f.write("\nSee [`nowhere`][pedi_opt.ball.ballistics.no_such_function].\n")
    r = _build(tmp_path / "mkdocs.yml", tmp_path / "site")
    assert r.returncode != 0
    assert "no_such_function" in r.stderr
