"""The report builder, from toy-case results files only."""

from __future__ import annotations

import json
import os
import re
from html.parser import HTMLParser
from pathlib import Path

import pypdf
import pytest

from reports import builder as report
from validation import registry, runner, runtime
from validation.runner import plan

TOY_PATH = str(Path(__file__).with_name("toy_case.py").resolve())
SECTION = {
    "title": "Pairwise profile comparison",
    "text": "Made by tools/compare_profiles.py.",
    "table": {"columns": ["profile", "kappa"], "rows": [["cosine", 0.61], ["smooth", 0.83]]},
}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """Toy results at the ci tier (one metric fails on purpose) plus an extra section; the report built."""
    tmp = tmp_path_factory.mktemp("report")
    results, out = tmp / "results", tmp / "build"
    runs = plan(["projectile"], "ci", {}, case_modules={"projectile": TOY_PATH})
    with pytest.MonkeyPatch.context() as mp:  # in-process runs: no ti.init inside the pytest process
        mp.setattr(
            runtime,
            "init",
            lambda arch, precision, threads=None: runtime.ArchInfo(arch, precision, "mock", threads),
        )
        res = [runner.execute_one(r, "cpu", "f64", results) for r in runs]
    runner.collect(runs, res, arch="cpu", precision="f64", results_dir=results)
    (results / "_sections").mkdir()
    (results / "_sections" / "profiles.json").write_text(json.dumps(SECTION))
    html_path, pdf_path = report.build(results, out)
    data = json.loads((results / "projectile" / "ci.json").read_text())
    return html_path, pdf_path, data


class _Refs(HTMLParser):
    def __init__(self):
        super().__init__()
        self.refs, self.ids, self.tags = [], set(), []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append((tag, a))
        self.refs += [a[k] for k in ("src", "href") if k in a]
        if "id" in a:
            self.ids.add(a["id"])


def _pdf_text(path: Path) -> str:
    return "\n".join(p.extract_text() for p in pypdf.PdfReader(str(path)).pages)


def test_both_files_are_built(built):
    html_path, pdf_path, _ = built
    assert html_path.name == "report.html" and pdf_path.name == "report.pdf"
    assert pdf_path.read_bytes().startswith(b"%PDF") and len(pypdf.PdfReader(str(pdf_path)).pages) >= 2
    assert (html_path.parent / "fig" / "projectile" / "ci" / "trajectory.png").is_file()


def test_pdf_contains_the_summary_values(built):
    _, pdf_path, data = built
    text = _pdf_text(pdf_path)
    rows = [report.metric_row("projectile", "ci", n, m) for n, m in data["metrics"].items()]
    assert len(rows) == 9  # 8 per-variant metrics + combined/range_ratio (the combine hook)
    for r in rows:
        for key in ("metric", "paper", "measured", "expected", "error", "tolerance", "result"):
            if r[key] != "—":
                assert r[key] in text, (key, r[key])
    assert "35.31" in text  # a paper value
    assert "Pairwise profile comparison" in text and "0.83" in text  # the extra section
    assert data["reference"] in " ".join(text.split())


def test_html_is_self_contained(built):
    html_path, _, _ = built
    p = _Refs()
    p.feed(html_path.read_text())
    imgs = [a for t, a in p.tags if t == "img"]
    assert imgs and all(a["src"].startswith("data:image/png;base64,") for a in imgs)
    for ref in p.refs:
        if ref.startswith("#"):
            assert ref[1:] in p.ids, ref
        else:
            assert ref.startswith("data:"), f"external or local reference {ref!r}"
    assert not any(t in ("link", "script") for t, _ in p.tags)
    assert "<style>" in html_path.read_text()


def test_failing_metric_is_rendered_red(built):
    html_path, pdf_path, data = built
    text = html_path.read_text()
    red, _ = report.STATUS_COLOURS[False]
    rows = re.findall(r'<tr class="(\w+)">(.*?)</tr>', text, flags=re.S)
    assert data["metrics"]["angle_deg=60/max_height"]["pass"] is False
    assert {cls for cls, body in rows if ">angle_deg=60/max_height<" in body} == {"fail"}
    assert {cls for cls, body in rows if ">angle_deg=60/range<" in body} == {"pass"}
    assert re.search(r"tr\.fail \{ background: " + red, text)
    # the PDF paints the failing rows with the same red
    r, g, b = (int(red[i : i + 2], 16) / 255 for i in (1, 3, 5))
    ops = []
    for page in pypdf.PdfReader(str(pdf_path)).pages:
        content = pypdf.generic.ContentStream(page.get_contents(), page.pdf)
        ops += [
            tuple(round(float(x), 3) for x in operands)
            for operands, op in content.operations
            if op == b"rg" and len(operands) == 3
        ]
    assert (round(r, 3), round(g, 3), round(b, 3)) in ops


def test_empty_results_make_a_report_saying_so(tmp_path, monkeypatch):
    calls = []
    real_replace = os.replace
    monkeypatch.setattr(os, "replace", lambda s, d: (calls.append((Path(s), Path(d))), real_replace(s, d))[1])
    html_path, pdf_path = report.build(tmp_path / "no-results", tmp_path / "out")
    assert "No results yet" in html_path.read_text() and "No results yet" in _pdf_text(pdf_path)
    assert sorted(d.name for _, d in calls) == ["report.html", "report.pdf"]  # both written atomically
    assert all(s.parent == d.parent and not s.exists() for s, d in calls)


def test_report_needs_no_case_module_for_its_tables(built, tmp_path):
    """A results file whose module is gone still gets its tables, with a note instead of figures."""
    _, _, data = built
    (tmp_path / "r" / "ghost").mkdir(parents=True)
    ghost = {**data, "case": "ghost", "module": str(tmp_path / "gone.py")}
    (tmp_path / "r" / "ghost" / "ci.json").write_text(json.dumps(ghost))
    assert "ghost" not in registry.discover()
    html_path, _ = report.build(tmp_path / "r", tmp_path / "out")
    text = html_path.read_text()
    assert "figures unavailable" in text and "angle_deg=30/range" in text
