"""pgrc-field, the field page, in a real browser (headless Chromium driven by Playwright).

A scripted supervisor scores a whole ``experiment=robot`` run on the synthetic world through the
page only — with bad answers refused beside their fields, a later, an undo, a replace, a failed
experiment and two tabs answering one experiment —, pgrc killed in the middle (and answers given while
it is down) then resumed, the page's server killed and restarted once; the run must end as the same
run scored through pgrc-tell with the same answers (journal record for record, results.json apart
from wall times). Without a token, a page served beyond 127.0.0.1 refuses every request.

Set ``PGRC_FIELD_SHOTS=DIR`` to keep the browser's screenshots (phone 390×844, desktop) and the
page's measured timings and weight in DIR.
"""

from __future__ import annotations

import json
import math
import os
import select
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from conftest import command
from supervisor import call, finished
from test_manual import simulated, stopped_bridge_run, waiting  # noqa: F401 (fixtures: a simulated start; a run
# waiting for answers, made once and copied for each test)

from pgrc.runs import records

pytestmark = pytest.mark.slow  # pgrc, pgrc-field and a browser as subprocesses

CHROMIUM = Path("/usr/bin/chromium")
ROBOT = ["experiment=robot", "scenario=synthetic", "progress=false"]
FAILED_ID, FAILED_WHY = 10, "fell over"  # the experiment both supervisors say failed
TIMEOUT = 60.0  # s: the longest any one step may take, however loaded the machine


def scrub(obj, drop=("wall_time", "provenance", "summary", "sim_time", "evaluator", "chain", "digest", "unread")):
    return records.scrub(obj, drop)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def serve(d: Path, port: int, host: str = "127.0.0.1") -> tuple[subprocess.Popen, str]:
    """pgrc-field on ``d``, and the address it printed (with its token beyond 127.0.0.1)."""
    p = subprocess.Popen(command("pgrc-field") + [str(d), "--host", host, "--port", str(port)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + TIMEOUT
    while time.monotonic() < deadline:
        ready, _, _ = select.select([p.stdout], [], [], 0.5)
        if ready:
            line = p.stdout.readline()
            assert line, p.stderr.read()
            if "http://" in line:
                url = line.split(": ", 2)[-1].strip()
                break
    else:
        p.kill()
        pytest.fail("pgrc-field printed no address")
    while time.monotonic() < deadline:  # listening
        try:
            with socket.create_connection((host, port), timeout=1):
                return p, url
        except OSError:
            time.sleep(0.1)
    p.kill()
    pytest.fail("pgrc-field does not listen")


def start_pgrc(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)


class Robot:
    """The experiments' 'robot': the run's own world, as tests/supervisor.py runs it."""

    def __init__(self, d: Path) -> None:
        from pgrc.evaluation.experiment import ExperimentRunner, RunnerSpec

        cfg = json.loads((d / "run.json").read_text())["config"]
        self.runner = ExperimentRunner(RunnerSpec(cfg["scenario"]["name"], cfg["scenario"]["options"],
                                                  tuple(cfg["plugins"]), cfg["faults"]["failure_penalty"]))

    def terms(self, e: dict) -> dict[str, float]:
        from pgrc.evaluation.experiment import Job

        o = self.runner.run(Job(tuple(e["chain"]), dict(e["params"]), e["terms"], e["seed"]))
        assert o.status == "ok", o.error
        return dict(o.terms)


def pending(d: Path) -> dict[int, dict]:
    try:
        return {e["id"]: e for e in json.loads((d / "pending.json").read_text())["experiments"]}
    except (OSError, ValueError):
        return {}


def answers(d: Path) -> bytes:
    try:
        return (d / "answers.jsonl").read_bytes()
    except FileNotFoundError:
        return b""


def scored_through_pgrc_tell(d: Path, args: list[str]) -> None:
    """The reference: the same run, every experiment told through pgrc-tell with the same answers."""
    p = start_pgrc(command("pgrc") + args + ["evaluator.ask=bridge", f"hydra.run.dir={d}"])
    robot, deadline = None, time.monotonic() + 4 * TIMEOUT
    try:
        while not finished(d):
            assert p.poll() in (None, 0) and time.monotonic() < deadline
            unanswered = json.loads(call("pgrc-ask", [str(d), "--unanswered"], False)[1] or "[]") \
                if (d / "pending.json").exists() else []
            for e in unanswered:
                robot = robot or Robot(d)
                words = ["--failed", FAILED_WHY] if e["id"] == FAILED_ID else [f"{k}={v!r}" for k, v in
                                                                               robot.terms(e).items()]
                code, out = call("pgrc-tell", [str(d), str(e["id"]), *words], False)
                assert code == 0, out
            time.sleep(0.05)
        assert p.wait(timeout=TIMEOUT) == 0
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)


class Page:
    """One browser tab on the field page, with the supervisor's moves."""

    def __init__(self, browser, url: str, width: int = 390, height: int = 844) -> None:
        self.tab = browser.new_page(viewport={"width": width, "height": height})
        self.tab.set_default_timeout(TIMEOUT * 1000)
        self.tab.goto(url)
        self.tab.wait_for_function("window.pgrcField && window.pgrcField.firstState")

    def next_id(self) -> int | None:
        return self.tab.evaluate("(() => { const c = document.querySelector('.exp.next'); "
                                 "return c ? Number(c.id.slice(4)) : null; })()")

    def fill(self, i: int, values: dict[str, object]) -> None:
        """Type ``values`` into experiment ``i``'s form (one round trip to the browser: the inputs'
        values set and their input events fired, as typing does)."""
        texts = {f"f-{i}-{k}": v if isinstance(v, str) else repr(v) for k, v in values.items()}
        self.tab.evaluate("texts => { for (const [id, text] of Object.entries(texts)) { const i = "
                          "document.getElementById(id); i.value = text; "
                          "i.dispatchEvent(new Event('input', {bubbles: true})); } }", texts)

    def done(self, i: int) -> None:
        """Wait until experiment ``i`` shows a saved answer, or its batch is gone (used by pgrc)."""
        from playwright.sync_api import TimeoutError as Timeout

        try:
            self.tab.wait_for_function(f"(() => {{ const c = document.getElementById('exp-{i}'); "
                                       f"return !c || c.classList.contains('done'); }})()")
        except Timeout:
            pytest.fail(f"experiment {i} not saved: {self.tab.text_content('#notice')!r}")

    def save(self, i: int, values: dict[str, object]) -> None:
        """Fill the form and save: the page's reply has come, and says saved."""
        # under load a live update may still be laying the card out: wait for its button, not a time
        self.tab.wait_for_selector(f"#exp-{i} .save", state="visible", timeout=120_000)
        self.fill(i, values)
        n = self.tab.evaluate("window.pgrcField.timings.length")
        self.tab.click(f"#exp-{i} .save", force=True)
        self.tab.wait_for_function(f"window.pgrcField.timings.length > {n}")
        last = self.tab.evaluate("window.pgrcField.timings.at(-1)")
        assert last["ok"], f"experiment {i} not saved: {self.tab.text_content('#notice')!r}"
        self.done(i)

    def refused(self, i: int, key: str) -> str:
        """The reason shown beside field ``key`` ("" : the form's own line) after a refused save."""
        spot = f"#exp-{i} .err[data-for='{key}']" if key else f"#exp-{i} .form-error"
        self.tab.wait_for_function(f"document.querySelector(\"{spot}\").textContent.length > 0")
        return self.tab.text_content(spot)

    def status(self) -> str:
        return self.tab.text_content("#status")


@pytest.mark.skipif(not CHROMIUM.exists(), reason="Debian's chromium is not installed (/usr/bin/chromium); "
                    ".ci/run installs it")
def test_a_robot_run_scored_through_the_page_equals_it_scored_through_pgrc_tell(tmp_path, simulated):
    from playwright.sync_api import sync_playwright

    args = ROBOT + ["budget.factor=1", f"start={simulated}"]
    ref = tmp_path / "told"
    scored_through_pgrc_tell(ref, args)

    d = tmp_path / "page"
    runs = [start_pgrc(command("pgrc") + args + ["evaluator.ask=bridge", f"hydra.run.dir={d}"])]
    servers: list[subprocess.Popen] = []
    robot = None
    seen: set[str] = set()
    measured: dict[str, object] = {}
    shots = os.environ.get("PGRC_FIELD_SHOTS")
    try:
        deadline = time.monotonic() + TIMEOUT
        while not (d / "run.json").exists():
            assert runs[0].poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        port = free_port()
        server, url = serve(d, port)
        servers.append(server)
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM),
                                         args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"])
            page = Page(browser, url)
            started = time.monotonic()
            measured["first_load_ms"] = page.tab.evaluate("window.pgrcField.firstState")
            measured["load_bytes"] = page.tab.evaluate(
                "performance.getEntriesByType('navigation').concat(performance.getEntriesByType('resource'))"
                ".reduce((n, e) => n + e.transferSize, 0)")
            later, big = None, math.inf
            deadline = time.monotonic() + 6 * TIMEOUT
            while not finished(d):
                assert time.monotonic() < deadline, f"the run did not finish; seen {sorted(seen)}"
                i = page.next_id()
                if i is None or i not in pending(d):
                    time.sleep(0.05)
                    continue
                e = pending(d)[i]
                robot = robot or Robot(d)
                right = robot.terms(e)
                if "bad" not in seen:  # every kind of bad answer the form can give: refused beside its field
                    seen.add("bad")
                    before = answers(d)
                    term = next(iter(e["terms"]))
                    page.fill(i, {term: "1.5"})
                    page.tab.click(f"#exp-{i} .save")
                    assert "outside [0, 1]" in page.refused(i, term)
                    page.fill(i, {term: "nan"})
                    page.tab.click(f"#exp-{i} .save")
                    assert "not finite" in page.refused(i, term)
                    page.fill(i, {term: "", "value": "7"})
                    page.tab.click(f"#exp-{i} .save")
                    assert "outside" in page.refused(i, "value") and "[0, 1]" in page.refused(i, "value")
                    page.tab.click(f"#exp-{i} .phases summary")  # open the phases' optional fields
                    page.fill(i, {"value": "", f"{e['roles'][0]}.duration": "3"})
                    page.tab.click(f"#exp-{i} .save")
                    assert "missing value" in page.refused(i, term)
                    page.fill(i, {f"{e['roles'][0]}.duration": "", term: "0.5"})
                    page.tab.click(f"#exp-{i} .failed")  # a score with "failed": refused, not dropped
                    assert "reason only" in page.refused(i, "")
                    page.fill(i, {term: ""})
                    page.tab.evaluate(f"document.querySelector('#exp-{i} .terms').append(Object.assign("
                                      f"document.createElement('input'), {{name: 'kick', value: '0.5'}}))")
                    page.tab.click(f"#exp-{i} .save")  # a key the experiment does not take (a stale form)
                    assert "unknown key 'kick'" in page.refused(i, "")
                    page.tab.evaluate(f"document.querySelector('#exp-{i} .terms input[name=kick]').remove()")
                    gone = page.tab.evaluate("fetch('api/answer', {method: 'POST', headers: {'Content-Type': "
                                             "'application/json'}, body: JSON.stringify({id: 999, seed: '1', "
                                             "action: 'score', values: {approach: '0.5'}})}).then(r => r.json())")
                    assert not gone["ok"] and "experiment 999 is not pending" in gone["error"]
                    assert answers(d) == before  # nothing written
                if len(e["chain"]) == 3 and later is None:  # the first kick experiment: later
                    later = i
                    page.tab.click(f"#exp-{i} .later")
                    page.tab.wait_for_function(f"document.querySelector('.exp.next').id !== 'exp-{i}'")
                    assert "later" in page.tab.get_attribute(f"#exp-{i}", "class")
                    seen.add("later")
                    continue
                if i == later:
                    seen.add("later answered")
                if i == FAILED_ID - 2:  # undo: a wrong answer withdrawn, then the right one
                    page.save(i, {t: 0.5 for t in right})
                    page.tab.click(f"#exp-{i} .undo")
                    page.tab.wait_for_function(f"!document.getElementById('exp-{i}').classList.contains('done')")
                    assert i not in _standing(d)
                    seen.add("undo")
                if i == FAILED_ID - 1:  # replace: a wrong answer replaced by the right one
                    page.save(i, {t: 0.25 for t in right})
                    page.tab.click(f"#exp-{i} .replace")
                    page.save(i, right)
                    assert _standing(d)[i]["terms"] == right
                    seen.add("replace")
                    continue
                if i == FAILED_ID:
                    page.tab.fill(f"#exp-{i} [name=reason]", FAILED_WHY)
                    page.tab.click(f"#exp-{i} .failed")
                    page.done(i)
                    seen.add("failed")
                    continue
                if i == FAILED_ID + 1:  # two tabs answer one experiment at once: exactly one is journaled
                    other = Page(browser, url)
                    for tab in (page, other):
                        tab.fill(i, right)
                    replies = [tab.tab.evaluate(f"document.querySelector('#exp-{i} form').requestSubmit()")
                               for tab in (page, other)]
                    assert replies == [None, None]
                    for tab in (page, other):
                        tab.tab.wait_for_function(f"window.pgrcField.timings.some(t => t.id === {i})")
                    oks = [tab.tab.evaluate(f"window.pgrcField.timings.filter(t => t.id === {i})[0].ok")
                           for tab in (page, other)]
                    assert sorted(oks) == [False, True]
                    loser = (page, other)[oks.index(False)]
                    assert "answered already" in loser.tab.text_content("#notice")
                    assert sum(1 for line in answers(d).splitlines() if json.loads(line)["id"] == i) == 1
                    other.tab.close()
                    seen.add("two tabs")
                    continue
                if i == FAILED_ID + 5:  # the state a load (or a live update) carries, a batch of 32 in the middle
                    big = max(pending(d))  # the last experiment of this batch
                    measured["state_bytes"] = page.tab.evaluate(
                        "fetch('api/state').then(r => r.text()).then(t => t.length)")
                if i == FAILED_ID + 5 and shots:  # the phone in a batch in the middle, some of it answered
                    Path(shots).mkdir(parents=True, exist_ok=True)
                    page.tab.evaluate("window.scrollTo(0, 0)")
                    page.tab.screenshot(path=str(Path(shots) / "field-phone.png"))
                if shots and "desktop" not in seen and i > big:
                    desk = Page(browser, url, 1280, 800)  # the desktop at the next batch: the curve has moved
                    desk.tab.screenshot(path=str(Path(shots) / "field-desktop.png"))
                    desk.tab.close()
                    seen.add("desktop")
                page.save(i, right)
                if i == FAILED_ID + 10:  # pgrc killed in the middle of a batch; answers go on meanwhile
                    os.killpg(runs[-1].pid, signal.SIGKILL)
                    runs[-1].wait()
                    page.tab.wait_for_function("document.querySelector('#status').className.includes('stopped')")
                    assert "pgrc is not running" in page.status()
                    seen.add("pgrc killed")
                if i == FAILED_ID + 12:
                    runs.append(start_pgrc(command("pgrc-resume") + [str(d)]))
                    seen.add("resumed")
                if i == FAILED_ID + 15:  # the server killed and restarted: the page reconnects by itself
                    assert json.loads(answers(d).splitlines()[-1])["id"] == i  # what it said was saved is
                    server.kill()
                    server.wait()
                    page.tab.wait_for_function("document.querySelector('#status').className.includes('offline')")
                    server, _ = serve(d, port)
                    servers.append(server)
                    page.tab.wait_for_function("!document.querySelector('#status').className.includes('offline')")
                    seen.add("server restarted")
            timings = page.tab.evaluate("window.pgrcField.timings")
            browser.close()
        assert runs[-1].wait(timeout=TIMEOUT) == 0
    finally:
        for server in servers:
            server.kill()
        for p in runs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
    assert seen >= {"bad", "later", "later answered", "undo", "replace", "failed", "two tabs", "pgrc killed",
                    "resumed", "server restarted"}, seen

    a, b = json.loads((ref / "results.json").read_text()), json.loads((d / "results.json").read_text())
    assert scrub(a) == scrub(b)
    ja = [json.loads(line) for line in (ref / "evaluations.jsonl").read_text().splitlines()]
    jb = [json.loads(line) for line in (d / "evaluations.jsonl").read_text().splitlines()]
    assert scrub(ja) == scrub(jb)
    assert {x.get("by") for x in map(json.loads, answers(d).splitlines())} == {"pgrc-field"}

    measured["scoring_s"] = time.monotonic() - started  # the page's supervisor, from the first page load
    saves = [t["ms"] for t in timings if t["ok"] and t["action"] in ("score", "replace", "failed")]
    measured.update(experiments=b["experiments"], saves=len(saves), save_ms_median=sorted(saves)[len(saves) // 2],
                    save_ms_max=max(saves))
    print(f"field page: {measured}")
    if shots:
        (Path(shots) / "field-measured.json").write_text(json.dumps(measured, indent=1) + "\n")
    assert measured["load_bytes"] < 100_000 and measured["save_ms_max"] < TIMEOUT * 1000


def _standing(d: Path) -> dict[int, dict]:
    from pgrc.evaluation.answers import read_answers

    return read_answers(d)


def fetch(url: str, body: dict | None = None, cookie: str | None = None) -> tuple[int, dict, bytes]:
    headers = {"Content-Type": "application/json"} if body is not None else {}
    if cookie:
        headers["Cookie"] = cookie
    req = urllib.request.Request(url, data=json.dumps(body).encode() if body is not None else None, headers=headers)
    try:
        with urllib.request.urlopen(req, timeout=TIMEOUT) as r:
            return r.status, dict(r.headers), r.read()
    except urllib.error.HTTPError as exc:
        return exc.code, dict(exc.headers), exc.read()


def test_beyond_the_loopback_every_request_needs_the_token(waiting):
    port = free_port()
    server, url = serve(waiting, port, host="127.0.0.2")
    try:
        base, token = url.split("?token=")
        assert base == f"http://127.0.0.2:{port}/" and len(token) >= 24
        answer = {"id": 1, "seed": str(pending(waiting)[1]["seed"]), "action": "score", "values": {"approach": "0.5"}}
        for path, body in (("", None), ("api/state", None), ("events", None), ("static/field.js", None),
                           ("api/answer", answer)):
            assert fetch(base + path, body)[0] == 403
            assert fetch(base + path + "?token=wrong", body)[0] == 403
        assert answers(waiting) == b""
        code, headers, _ = fetch(url)
        assert code == 200 and headers["set-cookie"].startswith(f"pgrc_field_token={token};")
        cookie = headers["set-cookie"].split(";")[0]
        code, _, raw = fetch(base + "api/state", cookie=cookie)
        assert code == 200 and [e["id"] for e in json.loads(raw)["experiments"]] == [1, 2]
        code, _, raw = fetch(base + "api/answer", answer, cookie=cookie)
        assert code == 200 and json.loads(raw)["ok"] and _standing(waiting)[1]["terms"] == {"approach": 0.5}
        code, _, raw = fetch(base + "api/answer", answer, cookie=cookie)  # a second answer: refused, told why
        assert code == 409 and "answered already" in json.loads(raw)["error"]
    finally:
        server.kill()
    local, _ = serve(waiting, port)
    try:  # on the loopback, no token; but only loopback names are served (no DNS rebinding)
        assert fetch(f"http://127.0.0.1:{port}/api/state")[0] == 200
        req = urllib.request.Request(f"http://127.0.0.1:{port}/api/state", headers={"Host": f"field.example:{port}"})
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(req, timeout=TIMEOUT)
        assert refused.value.code == 400
    finally:
        local.kill()


def test_pgrc_field_refuses_what_is_not_a_manual_run_in_one_line(tmp_path, waiting):
    d = tmp_path / "nothing"
    d.mkdir()
    r = subprocess.run(command("pgrc-field") + [str(d)], capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 2 and r.stderr.strip() == f"pgrc-field: error: {d} holds no pgrc run (no run.json)"
    r = subprocess.run(command("pgrc-field") + [str(waiting), "--port", "70000"], capture_output=True, text=True,
                       timeout=TIMEOUT)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "--port 70000" in r.stderr


def test_without_its_extra_pgrc_field_says_which_install_it_needs(waiting):
    # the web stack made unimportable, as in an install without the field extra
    code = ("import sys; sys.modules['starlette'] = sys.modules['uvicorn'] = None; "
            "from pgrc.commands.field import main; main(sys.argv[1:])")
    r = subprocess.run([sys.executable, "-c", code, str(waiting)], capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 2 and r.stderr.strip() == ('pgrc-field: error: the field page needs its web stack '
                                                      '(Starlette, uvicorn): pip install -e ".[field]"')
