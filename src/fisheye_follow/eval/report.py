"""The HTML report of a benchmark run, and the comparison of several runs.

``write_report(run_dir)`` turns what :func:`fisheye_follow.eval.benchmark.evaluate` wrote
(``results.json``, ``tables.md``, per-scenario pictures and videos) into ``index.html`` beside
them. ``compare_runs(dirs, out)`` puts several agents into one set of tables (``compare.md``) and
one page (``index.html``) with links to each run's own report.

The page is self-contained (relative links only, no scripts from the network). A small inline
script counts the pictures the browser actually decoded and writes ``data-images-loaded="k/n"``
on ``<body>``, which the headless-browser test reads.
"""

from __future__ import annotations

import html
import json
import os
from datetime import datetime, timezone
from pathlib import Path

from ..errors import FisheyeFollowError
from .benchmark import tables_markdown

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1200px; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }
th:first-child, td:first-child { text-align: left; }
thead { background: #eee; }
figure { display: inline-block; margin: 0.3em; vertical-align: top; }
figure img { max-width: 560px; border: 1px solid #ccc; }
video { max-width: 100%; border: 1px solid #ccc; }
.scenario { border-top: 2px solid #ddd; padding-top: 0.5em; }
.meta { color: #666; }
"""

_SCRIPT = """
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var ok = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length;
  document.body.setAttribute('data-images-loaded', ok + '/' + imgs.length);
});
"""


def markdown_tables_to_html(md: str) -> str:
    """The subset of Markdown the tables use: ``## headings``, pipe tables, plain lines."""
    out, rows = [], []

    def flush():
        if not rows:
            return
        head, body = rows[0], [r for r in rows[1:] if not all(set(c) <= set("-: ") for c in r)]
        out.append("<table><thead><tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in head) + "</tr></thead><tbody>")
        out.extend("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in body)
        out.append("</tbody></table>")
        rows.clear()

    for line in md.splitlines():
        s = line.strip()
        if s.startswith("|"):
            rows.append([c.strip() for c in s.strip("|").split("|")])
            continue
        flush()
        if s.startswith("#"):
            level = min(6, len(s) - len(s.lstrip("#")) + 1)
            out.append(f"<h{level}>{html.escape(s.lstrip('#').strip())}</h{level}>")
        elif s:
            out.append(f"<p>{html.escape(s)}</p>")
    flush()
    return "\n".join(out)


def _page(title: str, body: str) -> str:
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{html.escape(title)}</title>"
            f"<style>{_STYLE}</style></head>\n<body>\n<h1>{html.escape(title)}</h1>\n{body}\n"
            f"<script>{_SCRIPT}</script>\n</body></html>\n")


def load_results(run_dir) -> dict:
    path = Path(run_dir) / "results.json"
    if not path.is_file():
        raise FisheyeFollowError(f"{run_dir}: no results.json (run `fisheye-follow evaluate --out {run_dir}` first)")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise FisheyeFollowError(f"{path}: not valid JSON ({exc})") from exc


def write_report(run_dir) -> Path:
    """``index.html`` for one benchmark run directory; returns its path."""
    run = Path(run_dir)
    res = load_results(run)
    agent = res.get("agent", "agent")
    summary = res["mean_over_seeds"]
    parts = [f"<p class=\"meta\">agent <b>{html.escape(str(agent))}</b>, {res.get('seeds')} seed(s) per scenario, "
             f"machine {html.escape(str(res.get('machine', '?')))}, written "
             f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC. Metrics as in EVALUATION.md; each is the mean over "
             "seeds.</p>", markdown_tables_to_html(tables_markdown({agent: summary}))]
    parts.append("<h2>Scenarios</h2>")
    for name, s in summary.items():
        items = [f"<div class=\"scenario\" id=\"{html.escape(name)}\"><h3>{html.escape(name)}</h3>",
                 f"<p>avg/max e_long {s['avg_long_m']:.2f}/{s['max_long_m']:.2f} m, avg/max e_lat "
                 f"{s['avg_lat_m']:.2f}/{s['max_lat_m']:.2f} m, UJ {s['uj_per_km']:.1f}/km, collisions "
                 f"{s['collisions']}, tracking kept {s['tracking_kept']:.0%}</p>"]
        for suffix, caption in (("trajectory", "lead (yellow) and ego (green), seed 0"),
                                ("errors", "distance, speed, e_long, e_lat over time, seed 0")):
            f = run / f"{name}_{suffix}.png"
            if f.is_file():
                items.append(f"<figure><img src=\"{f.name}\" alt=\"{html.escape(name)} {suffix}\">"
                             f"<figcaption>{caption}</figcaption></figure>")
        v = run / f"{name}.mp4"
        if v.is_file():
            items.append(f"<p><video controls muted preload=\"metadata\" src=\"{v.name}\"></video><br>"
                         "fisheye view with the mask and planned waypoints, the sampled history frames, and the "
                         "masked BEV features</p>")
        parts.append("\n".join(items) + "</div>")
    path = run / "index.html"
    path.write_text(_page(f"fisheye-follow benchmark: {agent}", "\n".join(parts)))
    return path


def compare_runs(run_dirs, out_dir) -> tuple[str, Path]:
    """One table set for several runs; returns the Markdown and the path of the HTML page."""
    if not run_dirs:
        raise FisheyeFollowError("compare needs at least one run directory")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summaries, links = {}, []
    for d in run_dirs:
        res = load_results(d)
        name = str(res.get("agent", Path(d).name))
        if name in summaries:
            name = f"{name} ({Path(d).name})"
        summaries[name] = res["mean_over_seeds"]
        report = Path(d) / "index.html"
        if not report.is_file():
            report = write_report(d)
        links.append((name, os.path.relpath(report, out)))
    md = "# Comparison\n\n" + tables_markdown(summaries)
    (out / "compare.md").write_text(md)
    body = markdown_tables_to_html(md.split("\n", 2)[2]) + "<h2>Runs</h2><ul>" + "".join(
        f"<li><a href=\"{html.escape(href)}\">{html.escape(n)}</a></li>" for n, href in links) + "</ul>"
    page = out / "index.html"
    page.write_text(_page("fisheye-follow: agents compared", body))
    return md, page
