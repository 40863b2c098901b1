#!/usr/bin/env python3
"""Renders every report of `ibvs` in headless Chromium, as a reader would open it.

Runs `ibvs run task1`, `ibvs compare occlusion`, `ibvs sensitivity` and a small `ibvs study`,
then for each `report.html`:
  * takes a screenshot (PNG) to look at,
  * loads the page in a frame of a checker page and lists every image that did not load
    (`complete` false or `naturalWidth` 0): a broken image fails the check,
  * records Chromium's network log (every host resolving nowhere) and fails on any request the
    page started that is not a `file:` URL (the reports must fetch nothing from the network).
A control page with a remote and a missing image is checked first and must fail both checks.

Needs Debian's `chromium` package (`apt-get install -y chromium`). By hand:

    cargo build --release
    tests/cross/render_reports.py --ibvs target/release/ibvs --out /tmp/reports

Exit status 0 when every report passed; the screenshots are in OUT/screenshots/.
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-default-apps",
    "--disable-extensions",
    "--hide-scrollbars",
    "--host-resolver-rules=MAP * ~NOTFOUND",
]

CHECKER = """<!DOCTYPE html><html><head><meta charset="utf-8"></head><body>
<pre id="result">pending</pre>
<iframe id="f" src="report.html" style="width:1280px;height:2000px"></iframe>
<script>
document.getElementById('f').addEventListener('load', function () {
  var out = {images: 0, broken: [], error: null};
  try {
    var doc = this.contentDocument;
    var imgs = Array.prototype.slice.call(doc.images);
    out.images = imgs.length;
    imgs.forEach(function (i) {
      if (!i.complete || i.naturalWidth === 0) out.broken.push(i.getAttribute('src'));
    });
  } catch (e) { out.error = String(e); }
  document.getElementById('result').textContent = JSON.stringify(out);
});
</script></body></html>
"""


def chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    sys.exit("render_reports: chromium not found (apt-get install -y chromium)")


def run(cmd):
    print("+", " ".join(cmd), flush=True)
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        sys.stderr.write(r.stdout + r.stderr)
        sys.exit(f"render_reports: {cmd[1]} failed with status {r.returncode}")
    return r.stdout


def browse(browser, args, url):
    with tempfile.TemporaryDirectory() as profile:
        cmd = [browser, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *args, url]
        return subprocess.run(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=120
        )


def page_requests(netlog):
    """URLs the page asked for over the network, from Chromium's network log: every request
    job that a page started (the browser's own update and time checks have the initiator
    "not an origin"), other than file: URLs. None when there is no log."""
    try:
        d = json.load(open(netlog, encoding="utf-8", errors="replace"))
    except (OSError, ValueError):
        return None
    start = d["constants"]["logEventTypes"]["URL_REQUEST_START_JOB"]
    urls = set()
    for e in d.get("events", []):
        p = e.get("params", {})
        if e.get("type") != start or "url" not in p:
            continue
        if p.get("initiator") == "not an origin" or p["url"].startswith("file:"):
            continue
        urls.add(p["url"])
    return sorted(urls)


def control(browser, shots):
    """The checks must see what they look for: a page with a remote image must be caught."""
    d = tempfile.mkdtemp(prefix="ibvs-control-")
    page = os.path.join(d, "report.html")
    with open(page, "w", encoding="utf-8") as f:
        f.write('<!DOCTYPE html><html><body><img src="http://example.invalid/a.png">'
                '<img src="missing.png"></body></html>')
    problems = check_report(browser, "control", page, shots, 600, quiet=True)
    shutil.rmtree(d)
    caught_net = any(p.startswith("network requests") for p in problems)
    caught_img = any(p.startswith("broken images") and "missing.png" in p for p in problems)
    if not (caught_net and caught_img):
        sys.exit(f"render_reports: the control page was not caught: {problems}")
    print("control page with a remote and a missing image: both caught")


def check_report(browser, name, report, shots, height, quiet=False):
    url = "file://" + os.path.abspath(report)
    problems = []
    shot = os.path.join(shots, f"{name}.png")
    netlog = os.path.join(shots, f"{name}.netlog.json")
    browse(
        browser,
        [
            f"--screenshot={shot}",
            f"--window-size=1280,{height}",
            f"--log-net-log={netlog}",
            "--virtual-time-budget=10000",
        ],
        url,
    )
    if not os.path.isfile(shot):
        problems.append("no screenshot was written")
    remote = page_requests(netlog)
    if remote is None:
        problems.append("no network log was written")
    elif remote:
        problems.append(f"network requests: {remote}")
    # Broken images, through a checker page beside the report.
    checker = os.path.join(os.path.dirname(report), "__render_check.html")
    with open(checker, "w", encoding="utf-8") as f:
        f.write(CHECKER)
    try:
        r = browse(
            browser,
            ["--dump-dom", "--allow-file-access-from-files", "--virtual-time-budget=10000"],
            "file://" + os.path.abspath(checker),
        )
    finally:
        os.remove(checker)
    m = re.search(r'<pre id="result">(.*?)</pre>', r.stdout, re.S)
    if not m or m.group(1) == "pending":
        problems.append("the checker page did not report (" + r.stderr.strip()[-300:] + ")")
    else:
        res = json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))
        if res.get("error"):
            problems.append(f"checker: {res['error']}")
        if res.get("broken"):
            problems.append(f"broken images: {res['broken']}")
        if res.get("images", 0) == 0:
            problems.append("no image in the page")
        if not quiet:
            print(f"{name}: {res.get('images', 0)} images, {len(res.get('broken', []))} broken")
    return problems


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ibvs", default="target/release/ibvs", help="the ibvs binary")
    ap.add_argument("--out", default=None, help="folder for the reports and screenshots")
    ap.add_argument("--height", type=int, default=2400, help="screenshot height (px)")
    ap.add_argument("--trials", type=int, default=6, help="trials of the small study")
    a = ap.parse_args()
    browser = chromium()
    out = a.out or tempfile.mkdtemp(prefix="ibvs-reports-")
    os.makedirs(out, exist_ok=True)
    shots = os.path.join(out, "screenshots")
    os.makedirs(shots, exist_ok=True)
    reports = {}
    jobs = {
        "task1": ["run", "task1", "--backend", "cpu"],
        "compare": ["compare", "occlusion"],
        "sensitivity": ["sensitivity"],
        "study": ["study", "--trials", str(a.trials), "--seed", "7"],
    }
    for name, args in jobs.items():
        dest = os.path.join(out, name)
        if os.path.exists(dest):
            shutil.rmtree(dest)
        stdout = run([a.ibvs, *args, "--out", dest])
        m = re.search(r"report: (\S*report\.html)\s*$", stdout, re.M)
        if not m:
            sys.exit(f"render_reports: `ibvs {args[0]}` printed no report path:\n{stdout}")
        reports[name] = m.group(1)
    control(browser, shots)
    failed = False
    for name, report in reports.items():
        problems = check_report(browser, name, report, shots, a.height)
        for p in problems:
            print(f"{name}: {p}")
        failed |= bool(problems)
    print(f"screenshots in {shots}")
    print("FAILED" if failed else "all reports render with every image and no network request")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
