"""Build ``report.html`` and ``report.pdf`` from ``results/*/*.json`` alone.

Each results file (written by ``validation.runner``) becomes a section; its figures come from the
case module's ``figures(result, outdir)`` applied to that file's content, saved under
``<out>/fig/<case>/<tier>/``. Extra sections come from ``results/_sections/*.json``, each
``{"title": str, "text": str, "table": {"columns": [...], "rows": [[...], ...]}}``.
The HTML is self-contained (inline CSS, figures as base64 data URIs); the PDF is made with
reportlab platypus. Both are written atomically.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import os
import shutil
import sys
from datetime import datetime, timezone
from pathlib import Path

TIER_ORDER = ("paper", "ci", "smoke")
STATUS_TEXT = {True: "pass", False: "FAIL", None: "reported"}
# (HTML/PDF background, text colour) per result; red = fail
STATUS_COLOURS = {True: ("#d4edda", "#155724"), False: ("#f8d7da", "#721c24"), None: ("#eeeeee", "#333333")}
TEMPLATES = Path(__file__).resolve().parent / "templates"


def default_out_dir() -> Path:
    return Path("reports") / "_build"


# -- formatting (shared by HTML and PDF, and by the tests) -----------------------------------------


def fmt_value(x) -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return str(x).lower()
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        return f"{x:.6g}" if math.isfinite(x) else str(x)
    return str(x)


def fmt_error(err, tolerance: dict | None) -> str:
    if err is None or not isinstance(err, int | float):
        return "—"
    if not math.isfinite(err):
        return str(err)
    if tolerance is None or tolerance.get("kind") == "rel":
        return f"{100.0 * err:+.3g} %"
    return f"{err:+.3g}"


def fmt_tolerance(tolerance: dict | None) -> str:
    if not tolerance:
        return "—"
    v = float(tolerance["value"])
    return f"±{100.0 * v:.3g} % rel" if tolerance["kind"] == "rel" else f"±{v:.3g} abs"


def fmt_seconds(s) -> str:
    if s is None:
        return "—"
    if s < 1:
        return f"{s:.2g} s"
    return f"{s:.3g} s" if s < 100 else f"{s / 60:.1f} min"


def metric_row(case: str, tier: str, name: str, m: dict) -> dict:
    tol = m.get("tolerance")
    return {
        "case": case,
        "tier": tier,
        "metric": name,
        "paper": fmt_value(m.get("paper")),
        "measured": fmt_value(m.get("measured")),
        "expected": fmt_value(m.get("expected")),
        "error": fmt_error(m.get("error"), tol),
        "tolerance": fmt_tolerance(tol),
        "result": STATUS_TEXT[m.get("pass")],
        "status": {True: "pass", False: "fail", None: "info"}[m.get("pass")],
        "passed": m.get("pass"),
        "basis": m.get("basis") or "",
        "message": m.get("error_message") or "",
    }


# -- reading results -------------------------------------------------------------------------------


def _warn(msg: str) -> None:
    print(f"reports: warning: {msg}", file=sys.stderr)


def load_results(results_dir) -> list[dict]:
    """Every results file ``<results_dir>/<case>/<tier>.json`` (folders starting with '_' excluded)."""
    out = []
    for path in sorted(Path(results_dir).glob("*/*.json")):
        if path.parent.name.startswith("_"):
            continue
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            _warn(f"{path} unreadable: {exc}")
            continue
        if not isinstance(data, dict) or "case" not in data or "metrics" not in data:
            _warn(f"{path} is not a validation results file")
            continue
        data["_path"] = str(path)
        out.append(data)
    rank = {t: i for i, t in enumerate(TIER_ORDER)}
    return sorted(out, key=lambda d: (d["case"], rank.get(d.get("tier"), 99), d.get("tier", "")))


def load_sections(results_dir) -> list[dict]:
    out = []
    for path in sorted((Path(results_dir) / "_sections").glob("*.json")):
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            _warn(f"{path} unreadable: {exc}")
            continue
        table = data.get("table") or {}
        out.append(
            {
                "title": str(data.get("title") or path.stem),
                "text": str(data.get("text") or ""),
                "columns": [str(c) for c in table.get("columns", [])],
                "rows": [[fmt_value(c) for c in row] for row in table.get("rows", [])],
                "anchor": "section-" + path.stem,
            }
        )
    return out


# -- figures ---------------------------------------------------------------------------------------


def _case_module(result: dict):
    from validation import registry

    ref = result.get("module")
    if ref:
        try:
            return registry.load(ref)
        except Exception:  # noqa: BLE001 - try by name below
            pass
    found = registry.discover()
    if result["case"] in found:
        return registry.load(found[result["case"]])
    raise LookupError(f"case module for {result['case']!r} not found")


def make_figures(result: dict, fig_dir: Path) -> tuple[list[Path], str]:
    """(PNG paths, note) from the case's ``figures(result, fig_dir)``; note explains a failure."""
    try:
        module = _case_module(result)
    except Exception as exc:  # noqa: BLE001 - a report is still made without figures
        return [], f"figures unavailable: {exc}"
    fn = getattr(module, "figures", None)
    if fn is None:
        return [], ""
    if fig_dir.exists():
        shutil.rmtree(fig_dir)
    fig_dir.mkdir(parents=True)
    os.environ.setdefault("MPLBACKEND", "Agg")
    try:
        paths = [Path(p) for p in (fn({k: v for k, v in result.items() if k != "_path"}, fig_dir) or [])]
    except Exception as exc:  # noqa: BLE001
        return [], f"figures() failed: {type(exc).__name__}: {exc}"
    missing = [str(p) for p in paths if not p.is_file()]
    paths = [p for p in paths if p.is_file() and p.suffix.lower() == ".png"]
    return paths, (f"figures() returned missing files: {missing}" if missing else "")


# -- the report's content --------------------------------------------------------------------------


def _paragraphs(text: str) -> list[str]:
    return [" ".join(p.split()) for p in text.split("\n\n") if p.strip()]


def build_context(results_dir, out_dir) -> dict:
    results = load_results(results_dir)
    summary, cases = [], []
    for r in results:
        case, tier = r["case"], r.get("tier", "?")
        rows = [metric_row(case, tier, n, m) for n, m in r["metrics"].items()]
        summary += rows
        figs, note = make_figures(r, Path(out_dir) / "fig" / case / tier)
        v = r.get("versions", {})
        wall = r.get("wall_time_s", {}) or {}
        env = [
            ("python", v.get("python")),
            ("taichi", v.get("taichi")),
            ("numpy", v.get("numpy")),
            ("platform", v.get("platform")),
            ("git", f"{v.get('git', 'unknown')}" + (" (dirty)" if v.get("dirty") else "")),
            ("arch / precision", f"{r.get('arch')} / {r.get('precision')}"),
            (
                "backend",
                ", ".join(
                    sorted({str((x.get("arch_info") or {}).get("backend")) for x in r.get("variants", [])})
                ),
            ),
            ("wall time (sum of runs)", fmt_seconds(wall.get("total"))),
            ("elapsed", fmt_seconds(wall.get("elapsed"))),
            ("param hash", str(r.get("param_hash", ""))[:16]),
            ("code version", str(r.get("code_version", ""))[:16]),
            ("created", r.get("created")),
            ("results file", r["_path"]),
        ]
        runs = [
            {
                "label": x.get("label"),
                "ok": x.get("ok"),
                "wall": fmt_seconds(x.get("wall_time_s")),
                "overrides": ", ".join(
                    f"{k}={fmt_value(val)}"
                    for k, val in {**(x.get("variant") or {}), **(x.get("overrides") or {})}.items()
                )
                or "—",
                "error": (x.get("error_message") or ""),
            }
            for x in r.get("variants", [])
        ]
        cases.append(
            {
                "case": case,
                "tier": tier,
                "anchor": f"case-{case}-{tier}",
                "passed": bool(r.get("passed")),
                "description": _paragraphs(r.get("description", "")),
                "reference": r.get("reference", ""),
                "assumptions": r.get("assumptions", []),
                "rows": rows,
                "env": env,
                "runs": runs,
                "figures": figs,
                "figure_note": note,
            }
        )
    n = {
        "pass": sum(1 for x in summary if x["passed"] is True),
        "fail": sum(1 for x in summary if x["passed"] is False),
        "info": sum(1 for x in summary if x["passed"] is None),
    }
    return {
        "title": "taichi-isph validation report",
        "generated": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "results_dir": str(results_dir),
        "summary": summary,
        "cases": cases,
        "sections": load_sections(results_dir),
        "counts": n,
        "empty": not results,
        "colours": STATUS_COLOURS,
    }


# -- HTML ------------------------------------------------------------------------------------------


def _data_uri(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def render_html(ctx: dict) -> str:
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATES),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    env.filters["data_uri"] = _data_uri
    return env.get_template("report.html.j2").render(**ctx)


# -- PDF -------------------------------------------------------------------------------------------


def _fonts() -> tuple[str, str]:
    """DejaVu Sans from matplotlib's data (Greek letters, ±, θ…), else Helvetica."""
    from reportlab.pdfbase import pdfmetrics
    from reportlab.pdfbase.ttfonts import TTFont

    try:
        import matplotlib

        ttf = Path(matplotlib.get_data_path()) / "fonts" / "ttf"
        if "DejaVuSans" not in pdfmetrics.getRegisteredFontNames():
            pdfmetrics.registerFont(TTFont("DejaVuSans", str(ttf / "DejaVuSans.ttf")))
            pdfmetrics.registerFont(TTFont("DejaVuSans-Bold", str(ttf / "DejaVuSans-Bold.ttf")))
        return "DejaVuSans", "DejaVuSans-Bold"
    except Exception:  # noqa: BLE001
        return "Helvetica", "Helvetica-Bold"


def render_pdf(ctx: dict) -> bytes:
    from reportlab.lib import colors
    from reportlab.lib.pagesizes import A4, landscape
    from reportlab.lib.styles import ParagraphStyle, getSampleStyleSheet
    from reportlab.lib.units import cm
    from reportlab.platypus import Image, LongTable, Paragraph, SimpleDocTemplate, Spacer, TableStyle

    font, bold = _fonts()
    ss = getSampleStyleSheet()
    body = ParagraphStyle("body", parent=ss["BodyText"], fontName=font, fontSize=9, leading=11.5)
    cell = ParagraphStyle("cell", parent=body, fontSize=7.5, leading=9)
    head = ParagraphStyle("head", parent=cell, fontName=bold)
    h1 = ParagraphStyle("h1", parent=ss["Heading1"], fontName=bold)
    h2 = ParagraphStyle("h2", parent=ss["Heading2"], fontName=bold)
    h3 = ParagraphStyle("h3", parent=ss["Heading3"], fontName=bold)
    esc = lambda s: html.escape(str(s), quote=False)
    page = landscape(A4)
    width = page[0] - 3 * cm

    def table(columns, rows, statuses=None, col_widths=None):
        data = [[Paragraph(esc(c), head) for c in columns]]
        data += [[Paragraph(esc(c), cell) for c in row] for row in rows]
        t = LongTable(data, colWidths=col_widths, repeatRows=1)
        style = [
            ("GRID", (0, 0), (-1, -1), 0.4, colors.HexColor("#999999")),
            ("BACKGROUND", (0, 0), (-1, 0), colors.HexColor("#dddddd")),
            ("VALIGN", (0, 0), (-1, -1), "TOP"),
        ]
        for i, st in enumerate(statuses or []):
            style.append(("BACKGROUND", (0, i + 1), (-1, i + 1), colors.HexColor(STATUS_COLOURS[st][0])))
        t.setStyle(TableStyle(style))
        return t

    story = [
        Paragraph(esc(ctx["title"]), h1),
        Paragraph(esc(f"Generated {ctx['generated']} from {ctx['results_dir']}."), body),
        Spacer(1, 6),
    ]
    if ctx["empty"]:
        story.append(
            Paragraph("No results yet: run <i>python -m reproduce</i> or <i>taichi-isph validate</i>.", body)
        )
    else:
        c = ctx["counts"]
        story += [
            Paragraph(esc(f"Summary: {c['pass']} pass, {c['fail']} fail, {c['info']} reported only."), h2)
        ]
        cols = ["case", "tier", "metric", "paper", "ours", "expected", "error", "tolerance", "result"]
        rows = [
            [
                r["case"],
                r["tier"],
                r["metric"],
                r["paper"],
                r["measured"],
                r["expected"],
                r["error"],
                r["tolerance"],
                r["result"],
            ]
            for r in ctx["summary"]
        ]
        fr = [0.12, 0.06, 0.2, 0.09, 0.1, 0.1, 0.1, 0.13, 0.1]
        story.append(table(cols, rows, [r["passed"] for r in ctx["summary"]], [f * width for f in fr]))
    for case in ctx["cases"]:
        story += [
            Spacer(1, 10),
            Paragraph(
                esc(f"{case['case']} ({case['tier']}): {'passed' if case['passed'] else 'FAILED'}"), h2
            ),
        ]
        story += [Paragraph(esc(p), body) for p in case["description"]]
        story += [Paragraph("<b>Reference.</b> " + esc(case["reference"]), body)]
        if case["assumptions"]:
            story.append(Paragraph("Assumptions", h3))
            story += [Paragraph("• " + esc(a), body) for a in case["assumptions"]]
        for fig in case["figures"]:
            img = Image(str(fig))
            scale = min(1.0, (0.6 * width) / img.imageWidth, (10 * cm) / img.imageHeight)
            img.drawWidth, img.drawHeight = img.imageWidth * scale, img.imageHeight * scale
            story += [Spacer(1, 4), img]
        if case["figure_note"]:
            story.append(Paragraph(esc(case["figure_note"]), body))
        story.append(Paragraph("Metrics", h3))
        cols = ["metric", "paper", "ours", "expected", "error", "tolerance", "result", "basis / message"]
        rows = [
            [
                r["metric"],
                r["paper"],
                r["measured"],
                r["expected"],
                r["error"],
                r["tolerance"],
                r["result"],
                r["basis"] + (f" — {r['message']}" if r["message"] else ""),
            ]
            for r in case["rows"]
        ]
        fr = [0.17, 0.07, 0.08, 0.08, 0.08, 0.09, 0.07, 0.36]
        story.append(table(cols, rows, [r["passed"] for r in case["rows"]], [f * width for f in fr]))
        story.append(Paragraph("Runs", h3))
        story.append(
            table(
                ["variant", "overrides", "ok", "wall time", "error"],
                [
                    [x["label"], x["overrides"], "yes" if x["ok"] else "NO", x["wall"], x["error"]]
                    for x in case["runs"]
                ],
                [True if x["ok"] else False for x in case["runs"]],
                [f * width for f in (0.15, 0.25, 0.05, 0.1, 0.45)],
            )
        )
        story.append(Paragraph("Environment", h3))
        story.append(
            table(
                ["item", "value"],
                [[k, fmt_value(v)] for k, v in case["env"]],
                col_widths=[0.2 * width, 0.8 * width],
            )
        )
    for sec in ctx["sections"]:
        story += [Spacer(1, 10), Paragraph(esc(sec["title"]), h2)]
        story += [Paragraph(esc(p), body) for p in _paragraphs(sec["text"])]
        if sec["columns"]:
            story.append(table(sec["columns"], sec["rows"]))
    buf = io.BytesIO()
    doc = SimpleDocTemplate(
        buf,
        pagesize=page,
        leftMargin=1.5 * cm,
        rightMargin=1.5 * cm,
        topMargin=1.5 * cm,
        bottomMargin=1.5 * cm,
        title=ctx["title"],
        author="taichi-isph",
    )
    doc.build(story)
    return buf.getvalue()


# -- entry point -----------------------------------------------------------------------------------


def build(results_dir=None, out_dir=None) -> tuple[Path, Path]:
    """Write ``<out_dir>/report.html`` and ``<out_dir>/report.pdf`` atomically; return their paths."""
    from validation.atomic import atomic_write_bytes, atomic_write_text

    results_dir = (
        Path(results_dir)
        if results_dir is not None
        else Path(os.environ.get("TAICHI_ISPH_RESULTS", "results"))
    )
    out_dir = Path(out_dir) if out_dir is not None else default_out_dir()
    out_dir.mkdir(parents=True, exist_ok=True)
    ctx = build_context(results_dir, out_dir)
    html_path, pdf_path = out_dir / "report.html", out_dir / "report.pdf"
    atomic_write_text(html_path, render_html(ctx))
    atomic_write_bytes(pdf_path, render_pdf(ctx))
    return html_path, pdf_path
