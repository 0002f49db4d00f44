"""The results as a static site: ``eval/results/report/site/`` (written by ``make report``; opens from
the file system and from any static host, no server).

- ``index.html``: every table of the Markdown report (sortable by any column), each with the
  command that made it, and the figures;
- ``viewer.html``: a track replayed from its committed step log (simulator, method, scenario and
  seed chosen from the catalogue): top-down animation with play, pause, step, speed and a time
  slider, the lane-change target, speed / acceleration / slack plots whose cursor follows the
  replay, the failure point marked; the same seed in the other simulator and another method on it
  play beside it in lock-step. ``viewer.html#<key>`` opens one track;
- ``gallery.html``: the failed tracks of each simulator, method and scenario, grouped by failure
  class (:mod:`larl.taxonomy`), each a thumbnail of its failure moment that opens in the viewer.

Data reaches the pages as small script files (``data/catalogue.js``, ``data/tracks/*.js``:
browsers refuse ``fetch`` from ``file://``), numbers rounded to what a picture needs (0.1 m,
0.1 m/s). Not every track is carried: per run and scenario the failed tracks (at most
``MAX_FAILED``) and the first ``FIRST_TRACKS``, plus the same seeds in the other simulator and in
the other methods (for the lock-step panels). Plots use uPlot (MIT, vendored in
``larl/site_assets/``); everything else is plain HTML, CSS and JavaScript.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
from pathlib import Path

import markdown
import pandas as pd

from larl.config import LANE_WIDTH, get_scenario
from larl.evaluate import RUNS, read_track, track_file
from larl.paths import RESULTS

ASSETS = Path(__file__).resolve().parent / "site_assets"
SITE = RESULTS / "report" / "site"
SCREENSHOTS = RESULTS / "report" / "screenshots"  # the README's pictures (python -m larl.site --screenshots)
FIRST_TRACKS = 1  # per run and scenario, besides its failures
MAX_FAILED = 3  # failed tracks carried per run and scenario
NEIGHBOUR_SLOTS = ("ego.lead", "ego.follow", "target.lead", "target.follow", "left.lead", "left.follow",
                   "right.lead", "right.follow")
VEHICLE_LENGTH_DRAWN = 5.0  # [m] step logs give a neighbour's bumper gap, not its length: drawn as a car
# the command that makes each table (by name prefix); the rest come from `make report` over the runs
TABLE_COMMANDS = {"safety_suite": "make eval-safety", "robustness": "make eval-robustness",
                  "before_after": "python -m larl.before_after --ref adca6e6",
                  "training_seeds": "make eval-larl-seeds"}
DEFAULT_TABLE_COMMAND = "make report (over the runs of make eval-highway / make eval-sumo)"


def _round(values, digits: int = 1) -> list:
    return [None if v is None else round(float(v), digits) for v in values]


def track_payload(track: dict, config: dict, key: str, method: str) -> dict:
    """What the viewer draws of one track: the ego's pose and controls per step, the logged neighbours
    (id, centre along the road, lateral position) and the failure."""
    steps, metrics = track["steps"], track["metrics"]
    scenario = get_scenario(track["scenario"])
    lane_width = ((config.get("traffic_variant") or {}).get("road") or {}).get("lane_width") or LANE_WIDTH
    xs, ys = steps["x"], steps["y"]
    neighbours = []
    for k, row in enumerate(steps.get("neighbours") or [{}] * len(xs)):
        seen = {}
        for slot in NEIGHBOUR_SLOTS:
            if slot not in (row or {}):
                continue
            vid, gap, _, dy = row[slot]
            ahead = slot.endswith("lead")
            centre = xs[k] + (1 if ahead else -1) * (gap + VEHICLE_LENGTH_DRAWN)  # bumper gap → centre, 5-m bodies
            seen.setdefault(vid, [vid, round(centre, 1), round(ys[k] + dy, 1)])
        neighbours.append(list(seen.values()))
    failure = metrics.get("failure_step")
    partner = None  # the collision partner's logged geometry (relative to the ego) at the failure step
    if failure is not None and (steps.get("collision_with") or [None] * (failure + 1))[failure]:
        partner = steps["collision_with"][failure]
    return {"key": key, "sim": track["sim"], "method": method, "scenario": track["scenario"],
            "index": track["index"], "seed": track["seed"], "lanes": scenario.lanes, "lane_width": lane_width,
            "dt": scenario.dt, "success": bool(metrics["success"]),
            "failure_class": metrics.get("failure_class"),
            "failure_step": failure, "failure": metrics.get("failure"), "partner": partner,
            "time": _round(steps["time"], 2), "x": _round(xs), "y": _round(ys, 2),
            "heading": _round(steps["heading"], 3),
            "speed": _round(steps["speed"]), "acceleration": _round(steps["acceleration"], 2),
            "slack_lon": _round(steps.get("slack_lon") or [0.0] * len(xs), 3),
            "slack_lat": _round(steps.get("slack_lat") or [0.0] * len(xs), 3),
            "target_lane": steps["target_lane"], "action": steps["action"], "neighbours": neighbours,
            # the MPC's predicted centres per step, every other one of the horizon (runs logged before it: None)
            "plan": None if not steps.get("plan") else [p and p[1::2] for p in steps["plan"]]}


def select_tracks(tracks: pd.DataFrame, runs: Path) -> list[tuple[Path, dict, str]]:
    """(track file, run config, method) of every track the site carries (see the module docstring), chosen
    from ``tracks``, the report's rows of the finished tracks (:func:`larl.report.load_tracks`)."""
    chosen: set[tuple[str, int]] = set()  # (scenario, index) carried in every run that has it
    for (_, scenario), g in tracks.groupby(["run", "scenario"]):
        failed = g.loc[~g["success"].astype(bool), "index"].sort_values().head(MAX_FAILED)
        chosen.update((scenario, int(index)) for index in [*range(FIRST_TRACKS), *failed])
    # every run's track for a chosen (scenario, index): the other simulator and the other methods
    carried = tracks[[key in chosen for key in zip(tracks["scenario"], tracks["index"], strict=True)]]
    carried = carried.sort_values(["run", "scenario", "index"])
    configs = {run: json.loads((Path(runs) / run / "config.json").read_text()) for run in set(carried["run"])}
    return [(track_file(Path(runs) / r.run, r.scenario, r.index), configs[r.run], r.method)
            for r in carried.itertuples()]


def track_key(config: dict, method: str, scenario: str, index: int) -> str:
    return re.sub(r"[^A-Za-z0-9.-]+", "_", f"{config['sim']}-{method}-{scenario}-{index:03d}")


def write_data(tracks: pd.DataFrame, runs: Path, out: Path) -> list[dict]:
    """``data/tracks/<key>.js`` per carried track of ``tracks`` and ``data/catalogue.js``; returns the catalogue."""
    tracks_dir = out / "data" / "tracks"
    tracks_dir.mkdir(parents=True, exist_ok=True)
    catalogue = []
    for path, config, method in select_tracks(tracks, runs):
        track = read_track(path)
        key = track_key(config, method, track["scenario"], track["index"])
        payload = track_payload(track, config, key, method)
        (tracks_dir / f"{key}.js").write_text(f"LARL.register({json.dumps(payload, separators=(',', ':'))});\n")
        failure = payload["failure_step"]
        catalogue.append({k: payload[k] for k in ("key", "sim", "method", "scenario", "index", "seed", "success",
                                                   "failure_class", "failure_step")}
                         | {"failure_time": None if failure is None else payload["time"][failure],
                            "plan": payload["plan"] is not None, "file": f"data/tracks/{key}.js"})
    (out / "data" / "catalogue.js").write_text(f"LARL.catalogue = {json.dumps(catalogue, indent=0)};\n")
    return catalogue


def report_sections(report: Path) -> list[dict]:
    """The report's tables in its order: name, title, the command that made it, and its HTML."""
    text = (report / "report.md").read_text()
    sections = []
    for md_file in report.glob("*.md"):
        if md_file.name == "report.md":
            continue
        body = md_file.read_text()
        title = body.splitlines()[0].strip("*")
        position = text.find(f"**{title}**")
        if position < 0:
            continue
        name = md_file.stem
        command = next((c for prefix, c in TABLE_COMMANDS.items() if name.startswith(prefix)), DEFAULT_TABLE_COMMAND)
        table = markdown.markdown("\n".join(body.splitlines()[2:]), extensions=["tables"])
        sections.append({"name": name, "title": title, "command": command, "position": position,
                         "html": table.replace("<table>", f'<table class="sortable" id="table-{name}">', 1)})
    return sorted(sections, key=lambda s: s["position"])


def _inline(text: str) -> str:
    """A Markdown title's inline code as HTML."""
    return re.sub(r"`([^`]+)`", r"<code>\1</code>", text)


def _page(title: str, body: str, scripts: tuple[str, ...] = ()) -> str:
    tags = "\n".join(f'<script src="{s}"></script>' for s in scripts)
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{title} · larl</title>
<link rel="stylesheet" href="assets/site.css">
<link rel="stylesheet" href="assets/uPlot.min.css">
</head>
<body>
<nav><a href="index.html">Tables</a> · <a href="viewer.html">Track viewer</a> ·
<a href="gallery.html">Failure gallery</a></nav>
<main>
<h1>{title}</h1>
{body}
</main>
<script src="assets/larl.js"></script>
{tags}
</body>
</html>
"""


def write_pages(report: Path, out: Path) -> None:
    sections = report_sections(report)
    figures = re.findall(r"!\[([^\]]*)\]\(eval/results/report/([^)]+)\)", (report / "report.md").read_text())
    (out / "figures").mkdir(exist_ok=True)
    blocks = []
    for s in sections:
        blocks.append(f'<section id="{s["name"]}"><h2>{_inline(s["title"])}</h2>\n'
                      f'<p class="command">Made by <code>{s["command"]}</code>; '
                      f'<a href="../{s["name"]}.csv">CSV</a>, <a href="../{s["name"]}.tex">LaTeX</a></p>\n'
                      f'{s["html"]}</section>')
    for alt, name in figures:
        shutil.copy(report / name, out / "figures" / name)
        blocks.append(f'<figure><img src="figures/{name}" alt="{alt}"><figcaption>{alt} '
                      f'(<code>make report</code>)</figcaption></figure>')
    toc = "".join(f'<li><a href="#{s["name"]}">{_inline(s["title"])}</a></li>' for s in sections)
    intro = ("<p>Every table of <code>eval/results/report/report.md</code>, regenerated by <code>make report</code>. "
             "Click a column header to sort.</p>")
    (out / "index.html").write_text(_page("larl results", f"{intro}<ul class='toc'>{toc}</ul>\n" + "\n".join(blocks),
                                          ("assets/tables.js",)))
    viewer = """
<div class="controls">
  <label>Simulator <select id="pick-sim"></select></label>
  <label>Method <select id="pick-method"></select></label>
  <label>Scenario <select id="pick-scenario"></select></label>
  <label>Seed <select id="pick-seed"></select></label>
  <label>Compare with <select id="pick-other-method"></select></label>
</div>
<div class="controls">
  <button id="play" type="button">Play</button>
  <button id="step-back" type="button" aria-label="one step back">&#9664;</button>
  <button id="step" type="button" aria-label="one step forward">&#9654;</button>
  <label>Speed <select id="speed"><option>0.5</option><option selected>1</option><option>2</option>
  <option>4</option></select>&times;</label>
  <span id="clock" data-frame="0">t = 0.0 s</span>
  <span id="failure-marker" hidden></span>
</div>
<div class="slider">
  <input id="time" type="range" min="0" max="0" value="0" aria-label="time"><div id="slider-failure"></div>
</div>
<div class="panels">
  <figure><canvas id="main" width="760" height="190"></canvas>
    <figcaption id="main-caption"></figcaption></figure>
  <figure><canvas id="other-sim" width="760" height="190"></canvas>
    <figcaption id="other-sim-caption"></figcaption></figure>
  <figure><canvas id="other-method" width="760" height="190"></canvas>
    <figcaption id="other-method-caption"></figcaption></figure>
</div>
<div id="plots"></div>
<p class="note">Ego blue (its lane-change target lane shaded, the MPC's plan over its horizon cyan, where the run
logged it), logged neighbours grey, the collision partner red. Neighbours are drawn 5 m long (step logs give their
bumper gaps).</p>
"""
    (out / "viewer.html").write_text(_page("Track viewer", viewer,
                                           ("assets/uPlot.iife.min.js", "data/catalogue.js", "assets/viewer.js")))
    (out / "gallery.html").write_text(_page("Failure gallery", '<div id="gallery"></div>',
                                            ("data/catalogue.js", "assets/gallery.js")))


def build_site(report: Path = RESULTS / "report", runs: Path = RUNS, out: Path | None = None,
               tracks: pd.DataFrame | None = None) -> Path:
    """Write the site for the report in ``report`` and the runs in ``runs``; ``tracks``: the report's rows of the
    tracks to show (default: the report's tables' tracks, :func:`larl.report.table_tracks`: a track's key names
    no training seed); returns its directory."""
    if tracks is None:
        from larl.report import load_tracks, table_tracks

        tracks = table_tracks(load_tracks(runs))
    out = Path(out) if out is not None else Path(report) / "site"
    if out.exists():
        shutil.rmtree(out)  # nothing of an older site survives
    (out / "assets").mkdir(parents=True)
    for asset in ASSETS.iterdir():
        shutil.copy(asset, out / "assets" / asset.name)
    write_data(tracks, runs, out)
    write_pages(Path(report), out)
    return out


def site_size(out: Path) -> int:
    """Bytes of every file of the site."""
    return sum(p.stat().st_size for p in Path(out).rglob("*") if p.is_file())


def screenshots(site: Path = SITE, out: Path = SCREENSHOTS) -> list[Path]:
    """``viewer.png`` (a track with the MPC plan in its log, else the latest failure; beside another method) and
    ``gallery.png`` of the built ``site``, taken in headless Chromium (Debian's ``chromium``)."""
    from playwright.sync_api import sync_playwright

    browser_path = shutil.which("chromium")
    if browser_path is None:
        raise SystemExit("no Chromium: install it with `apt-get install -y chromium` (`make setup` does)")
    catalogue = json.loads((site / "data" / "catalogue.js").read_text().split("=", 1)[1].rstrip().rstrip(";"))
    # a track whose log holds the MPC plan (a failed one first), else the latest failure
    planned = [e for e in catalogue if e["plan"]]
    failed = (min(planned, key=lambda e: (not e["method"].startswith("LA-RL"), e["success"])) if planned else
              max((e for e in catalogue if not e["success"]), key=lambda e: e["failure_step"], default=catalogue[0]))
    frame = max(0, failed["failure_step"] - 5) if failed["failure_step"] is not None else 40  # 1 s before, or 8 s in
    out.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=browser_path, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1280, "height": 1150})
        page.goto((site / "viewer.html").as_uri() + f"#{failed['key']}")
        page.wait_for_selector(f"body[data-loaded='{failed['key']}']")
        if page.locator("#pick-other-method option").count() > 1:  # another method on the same seed beside it
            page.select_option("#pick-other-method", index=1)
            page.wait_for_function("!document.getElementById('other-method-caption').textContent.includes('none')")
        page.fill("#time", str(frame))
        page.dispatch_event("#time", "input")
        page.screenshot(path=out / "viewer.png")
        page.goto((site / "gallery.html").as_uri())
        page.wait_for_timeout(1000)
        page.screenshot(path=out / "gallery.png")
        browser.close()
    return [out / "viewer.png", out / "gallery.png"]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--report", type=Path, default=RESULTS / "report")
    parser.add_argument("--runs", type=Path, default=RUNS)
    parser.add_argument("--screenshots", action="store_true",
                        help=f"only take the README's screenshots of the site `make report` built (into {SCREENSHOTS})")
    args = parser.parse_args(argv)
    if args.screenshots:
        if not (SITE / "index.html").is_file():
            raise SystemExit(f"no site at {SITE}: run `make report` first")
        print("\n".join(str(p) for p in screenshots(SITE)))
        return
    out = build_site(args.report, args.runs)
    print(f"{out}: {site_size(out) / 1e6:.1f} MB")


if __name__ == "__main__":
    main()
