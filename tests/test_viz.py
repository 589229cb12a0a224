"""Live view and replays: a real meshcat server, and a real browser (headless Chromium).

The browser tests drive Chromium through chromedriver's W3C WebDriver HTTP
interface (no Python package needed). They fail, and are not skipped, when
Chromium is missing. The browser runs with an unreachable proxy, so any
page that needed the network would break (loopback, the live server, is
never proxied).
"""

from __future__ import annotations

import base64
import io
import json
import os
import re
import shutil
import socket
import subprocess
import tempfile
import time
import urllib.error
import urllib.request

import numpy as np
import pinocchio as pin
import pytest
import umsgpack

from framework.cli import main
from framework.config import load_config
from framework.model import RobotModel
from framework.robots import load_example_robot
from framework.scenario import Scenario, load_robot
from framework.simulation import run_scenario
from framework.studies.runner import Job, run_jobs
from framework.viz import LiveView, MeshcatConnection, Recording, RobotScene, load_viewer_models, write_replay
from framework.viz import connection as connection_module
from framework.viz.scene import CHUNK_POINTS

from .conftest import PAPER_CONFIG, PAPER_URDF, ROOT

INSTALL = ("install it with: apt-get update && apt-get install -y chromium chromium-driver "
           "(Debian packages; .ci/run does this)")
BROWSER_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                "--disable-quic", "--no-first-run", "--disable-component-update", "--disable-sync",
                "--window-size=800,600", "--proxy-server=http://127.0.0.1:9"]


# -- helpers ------------------------------------------------------------------

def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Browser:
    """Headless Chromium through chromedriver (W3C WebDriver over HTTP)."""

    def __init__(self, chromium: str, driver: str):
        self.profile = tempfile.mkdtemp(prefix="chromium-profile-")
        port = _free_port()
        self.driver = subprocess.Popen([driver, f"--port={port}"], stdout=subprocess.DEVNULL,
                                       stderr=subprocess.DEVNULL)
        self.base = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + 10
        while True:
            try:
                self._call("GET", "/status")
                break
            except (urllib.error.URLError, ConnectionError):
                if time.monotonic() > deadline:
                    self.close()
                    pytest.fail(f"chromedriver ({driver}) did not start within 10 s")
                time.sleep(0.05)
        options = {"binary": chromium, "args": BROWSER_ARGS + [f"--user-data-dir={self.profile}"]}
        self.session = self._call("POST", "/session",
                                  {"capabilities": {"alwaysMatch": {"goog:chromeOptions": options}}})["sessionId"]

    def _call(self, method: str, path: str, body=None):
        data = json.dumps(body).encode() if body is not None else None
        request = urllib.request.Request(self.base + path, data=data, method=method,
                                         headers={"Content-Type": "application/json"})
        with urllib.request.urlopen(request, timeout=60) as response:
            return json.loads(response.read())["value"]

    def _session(self, method: str, path: str, body=None):
        return self._call(method, f"/session/{self.session}{path}", body)

    def open(self, url: str) -> None:
        self._session("POST", "/url", {"url": url})

    def js(self, script: str, *args):
        return self._session("POST", "/execute/sync", {"script": script, "args": list(args)})

    def wait_for(self, script: str, timeout: float = 20.0, *args):
        """Poll a script until it returns something true; return it."""
        deadline = time.monotonic() + timeout
        while True:
            value = self.js(script, *args)
            if value:
                return value
            if time.monotonic() > deadline:
                pytest.fail(f"the page never satisfied: {script}")
            time.sleep(0.05)

    def screenshot(self) -> np.ndarray:
        """The page after two more animation frames, as an (H, W, 3) array."""
        from PIL import Image

        self._session("POST", "/execute/async", {
            "script": "const done = arguments[arguments.length - 1];"
                      "viewer.set_dirty(); requestAnimationFrame(() => requestAnimationFrame(() => done(1)));",
            "args": []})
        png = base64.b64decode(self._session("GET", "/screenshot"))
        keep = os.environ.get("VIZ_TEST_SCREENSHOTS")  # a folder: keep every screenshot, to look at
        if keep:
            os.makedirs(keep, exist_ok=True)
            with open(os.path.join(keep, f"{len(os.listdir(keep)):02d}.png"), "wb") as f:
                f.write(png)
        return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)

    def close(self) -> None:
        try:
            if getattr(self, "session", None):
                self._call("DELETE", f"/session/{self.session}")
        except (urllib.error.URLError, ConnectionError):
            pass
        finally:
            self.driver.terminate()
            self.driver.wait(timeout=10)
            shutil.rmtree(self.profile, ignore_errors=True)


def _wait_for_scene(browser: Browser, models) -> None:
    """Wait until the page has the whole scene: the camera, sent after the robot, is in place."""
    from framework.viz.scene import CAMERA_DIRECTION

    x, y, z = models.reach() * CAMERA_DIRECTION
    browser.wait_for(MESH_COUNT)
    browser.wait_for(f"const [x, y, z] = (() => {{ {CAMERA} }})();"
                     f"return Math.abs(x - {x}) + Math.abs(y - {z}) + Math.abs(z + {y}) < 1e-6;")


def _differing(a: np.ndarray, b: np.ndarray) -> float:
    """Fraction of pixels whose colour differs by more than 40 (of 255) in some channel."""
    assert a.shape == b.shape
    return float(np.mean(np.abs(a - b).max(axis=2) > 40))


SHOW_ROBOT = """
const node = viewer.scene_tree.find(["meshcat"]);
for (const name of ["robot", "ghost", "paths"]) node.find([name]).object.visible = arguments[0];
viewer.set_dirty(); return true;"""
CAMERA = "const p = viewer.camera.position; return [p.x, p.y, p.z];"
MESH_COUNT = """
let n = 0; viewer.scene_tree.find(["meshcat", "robot"]).object.traverse(o => { if (o.isMesh) n++; });
return n;"""


def _server_scene(connection: MeshcatConnection) -> list[dict]:
    """The commands a meshcat server holds, decoded (its scene, as a newly opened page gets it)."""
    page = connection.window.get_scene()
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)', page)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def _placements(models, q) -> dict[str, np.ndarray]:
    data, geometry_data = models.model.createData(), models.visual.createData()
    pin.forwardKinematics(models.model, data, q)
    pin.updateGeometryPlacements(models.model, data, models.visual, geometry_data)
    return {f"/meshcat/robot/visuals/{g.name}": geometry_data.oMg[i].homogeneous
            for i, g in enumerate(models.visual.geometryObjects)}


def _ticks(robot: RobotModel, duration: float, dt: float = 1e-4):
    """(t, q, q_d) of a made-up motion, one per control tick."""
    amplitude = 0.4 * np.ones(robot.nv)
    for k in range(int(round(duration / dt)) + 1):
        t = k * dt
        yield t, robot.configuration(amplitude * np.sin(2 * t)), robot.configuration(amplitude * np.sin(2 * t + 0.3))


class FakeClock:
    """A wall clock that advances only when slept on, or by a fixed step per tick."""

    def __init__(self):
        self.now, self.reads = 0.0, 0

    def __call__(self) -> float:
        self.reads += 1
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += seconds


# -- fixtures -----------------------------------------------------------------

@pytest.fixture(scope="module")
def server():
    connection = MeshcatConnection()
    yield connection
    connection.close()


@pytest.fixture(scope="module")
def browser():
    chromium = next((shutil.which(n) for n in ("chromium", "chromium-browser") if shutil.which(n)), None)
    driver = shutil.which("chromedriver")
    if chromium is None or driver is None:
        missing = " and ".join(n for n, p in (("chromium", chromium), ("chromedriver", driver)) if p is None)
        pytest.fail(f"{missing} not found on PATH: the browser tests need headless Chromium; {INSTALL}")
    b = Browser(chromium, driver)
    yield b
    b.close()


@pytest.fixture(scope="module")
def paper() -> RobotModel:
    return RobotModel.from_urdf(PAPER_URDF)


@pytest.fixture(scope="module")
def ur5() -> RobotModel:
    return load_example_robot("ur5")


# -- a real meshcat server ------------------------------------------------------

@pytest.mark.parametrize("name", ["paper", "ur5"])
def test_robot_loads_and_receives_frames_on_a_real_server(server, name, request):
    robot = request.getfixturevalue(name)
    models = load_viewer_models(robot)
    clock = FakeClock()
    view = LiveView(RobotScene(models, server.visualizer), realtime_factor=1.0, clock=clock, sleep=clock.sleep)
    for t, q, qd in _ticks(robot, 0.2):
        view(t, q, qd)
        last = q
    assert view.frames == 7 and view.lost is None  # t = 0, 1/30, ..., 6/30 s at 30 Hz, paced to the clock
    assert clock.now == pytest.approx(0.2, abs=1e-3)

    commands = _server_scene(server)
    objects = {c["path"] for c in commands if c["type"] == "set_object"}
    transforms = {c["path"]: c["matrix"] for c in commands if c["type"] == "set_transform"}
    expected = _placements(models, last)
    assert len(expected) == models.visual.ngeoms > 0 and set(expected) <= objects
    assert {f"/meshcat/ghost/visuals/{g.name}" for g in models.ghost.geometryObjects} <= objects
    assert {"/meshcat/paths/actual/00000", "/meshcat/paths/desired/00000"} <= objects
    for path, matrix in expected.items():  # the server holds the last frame's placements
        np.testing.assert_allclose(np.reshape(transforms[path], (4, 4), order="F"), matrix, atol=1e-5)


def test_cli_runs_viz_and_replay_against_a_running_server(server, tmp_path, capsys):
    out, replay = tmp_path / "out", tmp_path / "replay.html"
    code = main(["reproduce", "--duration", "0.1", "--zmq-url", server.zmq_url, "--realtime-factor", "0",
                 "--html", str(replay), "--out", str(out), "--workers", "2"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert f"meshcat: open {server.web_url}" in captured.out
    assert "viewer: " in captured.out and f"wrote the replay {replay}" in captured.out
    assert (out / "metrics.json").is_file() and replay.stat().st_size > 500_000
    objects = {c["path"] for c in _server_scene(server) if c["type"] == "set_object"}
    assert "/meshcat/paths/actual/00000" in objects


def test_the_watched_run_runs_in_this_process_and_gives_the_same_log():
    import dataclasses

    config = load_config(PAPER_CONFIG)
    config = dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, duration=0.01))
    jobs = [Job("ctc_tosm", config, "ctc", "tosm"), Job("proposed_tosm", config, "proposed", "tosm")]
    pids = []
    watched = run_jobs(jobs, workers=2, show_progress=False,
                       monitors={"proposed_tosm": lambda t, q, qd: pids.append(os.getpid())})
    plain = run_jobs(jobs, workers=1, show_progress=False)
    assert pids == [os.getpid()] * 101
    for label in plain:
        np.testing.assert_array_equal(watched[label].position, plain[label].position)


# -- the viewer never breaks a run --------------------------------------------------

def _listening_socket():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen()
    return s


@pytest.mark.parametrize("case", ["nothing-there", "port-taken", "not-an-address", "server-missing"])
def test_a_viewer_that_cannot_start_fails_before_simulating(case, tmp_path, capsys, monkeypatch):
    if case != "server-missing":  # nothing answers: the deadline is what is tested, keep it short
        monkeypatch.setattr(connection_module, "CONNECT_TIMEOUT", 0.5)
    out = tmp_path / "out"
    args = ["reproduce", "--duration", "0.05", "--out", str(out)]
    listener = None
    if case == "nothing-there":
        url, message = f"tcp://127.0.0.1:{_free_port()}", "no meshcat server answered at tcp://127.0.0.1:"
        args += ["--zmq-url", url]
    elif case == "port-taken":  # something that is not meshcat listens there
        listener = _listening_socket()
        args += ["--zmq-url", f"tcp://127.0.0.1:{listener.getsockname()[1]}"]
        message = "no meshcat server answered at"
    elif case == "not-an-address":
        args += ["--zmq-url", "localhost:6000"]
        message = '"localhost:6000" is not a ZeroMQ address'
    else:
        monkeypatch.setattr(connection_module, "SERVER_MODULE", "no_such_meshcat_server")
        args += ["--viz"]
        message = "the meshcat server exited at startup"
    try:
        assert main(args) == 2
    finally:
        if listener is not None:
            listener.close()
    err = capsys.readouterr().err
    assert message in err, err
    assert not out.exists()  # nothing was simulated


@pytest.mark.slow
def test_a_lost_viewer_is_reported_once_and_the_run_goes_on(paper, capsys):
    import dataclasses

    connection = MeshcatConnection(request_timeout=1.0)
    try:
        view = LiveView(RobotScene(load_viewer_models(paper), connection.visualizer), realtime_factor=1.0)

        def monitor(t, q, qd):
            if t >= 0.09 and connection.process.poll() is None:
                connection.process.kill()
            view(t, q, qd)

        config = load_config(PAPER_CONFIG)
        config = dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, duration=0.3))
        log = run_scenario(Scenario.from_config(config), "ctc", "tosm", monitor=monitor)
    finally:
        connection.close()
    err = capsys.readouterr().err
    assert err.count("warning: viewer lost") == 1, err
    assert view.lost is not None and view.frames == 3  # t = 0, 1/30, 2/30 s; the one at 0.1 s failed
    assert len(log.time) == 3001 and log.diverged is None


PAPER_WITH_MISSING_MESHES = PAPER_URDF.read_text().replace(
    '<geometry><sphere radius="0.08"/></geometry>',
    '<geometry><sphere radius="0.08"/></geometry>\n    </visual>\n    <visual>\n'
    '      <geometry><mesh filename="package://nowhere/meshes/gone.stl"/></geometry>')


def test_missing_meshes_warn_once_and_the_dynamics_run(tmp_path, capsys):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(PAPER_WITH_MISSING_MESHES)
    models = load_viewer_models(RobotModel.from_urdf(urdf))
    err = capsys.readouterr().err
    assert err.count("warning:") == 1 and "package://nowhere/meshes/gone.stl" in err
    assert models.missing_meshes == ("package://nowhere/meshes/gone.stl",)
    assert models.visual.ngeoms == 5  # the base box, two cylinders, two spheres

    replay = tmp_path / "replay.html"
    code = main(["track", "--urdf", str(urdf), "--controller", "ctc", "--duration", "0.05",
                 "--html", str(replay), "--out", str(tmp_path / "out")])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert captured.err.count("warning:") == 1 and replay.is_file()
    assert (tmp_path / "out" / "metrics.json").is_file()


def test_locked_joints_leave_the_viewer_on_the_dynamics_joints():
    robot = load_robot(load_config(ROOT / "robots" / "panda.toml"))
    models = load_viewer_models(robot)
    assert models.model.nq == robot.nq == 7
    assert models.visual.ngeoms > 7  # links and hand, finger meshes kept at the locked pose


def test_display_rate_and_pacing_follow_the_realtime_factor(paper):
    for factor, frames, wall in ((1.0, 31, 1.0), (2.0, 16, 0.5), (0.5, 61, 2.0)):
        clock = FakeClock()
        shown = []

        class Scene:
            def __init__(self, shown=shown):
                self.shown = shown

            def show(self, q, qd):
                self.shown.append(q)

        view = LiveView(Scene(), realtime_factor=factor, clock=clock, sleep=clock.sleep)
        for t, q, qd in _ticks(paper, 1.0):
            view(t, q, qd)
        assert (view.frames, len(shown)) == (frames, frames)  # 30 frames per wall-clock second
        assert clock.now == pytest.approx(wall, abs=1e-3)

    clock = FakeClock()  # as fast as possible: never sleeps; the clock is read once a simulated ms
    view = LiveView(Scene(), realtime_factor=0, clock=clock, sleep=pytest.fail)
    for t, q, qd in _ticks(paper, 1.0):
        clock.now = t * 0.5  # a simulation twice as fast as real time
        view(t, q, qd)
    assert view.frames in (15, 16) and clock.reads < 1100  # 30 Hz over 0.5 s of wall-clock time


def test_the_paths_grow_in_chunks(server, paper):
    scene = RobotScene(load_viewer_models(paper), server.visualizer)
    for _, (_, q, qd) in zip(range(2 * CHUNK_POINTS + 1), _ticks(paper, 1.0)):
        scene.show(q, qd)
    objects = {c["path"] for c in _server_scene(server) if c["type"] == "set_object"}
    assert {f"/meshcat/paths/actual/0000{i}" for i in range(3)} <= objects


def test_view_command_shows_a_model(server, capsys, monkeypatch):
    assert main(["view", "--robot", "ur5", "--zmq-url", server.zmq_url]) == 0
    out = capsys.readouterr().out
    assert f"open {server.web_url}" in out and "end-effector frame tool0" in out
    assert main(["view", "--urdf", str(PAPER_URDF), "--no-wait"]) == 0  # starts and stops its own server
    assert "meshcat: open http://" in capsys.readouterr().out


@pytest.mark.parametrize("args,message", [
    (["--realtime-factor", "2"], "--realtime-factor paces the live view; add --viz"),
    (["--viz", "--realtime-factor", "-1"], "argument --realtime-factor: must be a finite number ≥ 0, got '-1'"),
    (["--html", "."], "is a folder; give a file name"),
])
def test_bad_viewer_options_fail_before_simulating(args, message, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["reproduce", "--duration", "0.05", "--out", str(out), *args]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


# -- a real browser -----------------------------------------------------------------

@pytest.mark.browser
def test_live_page_shows_the_robot_and_follows_frames(server, browser, paper, ur5):
    for robot, name in ((paper, "link2_1"), (ur5, "forearm_link_0")):
        models = load_viewer_models(robot)
        scene = RobotScene(models, server.visualizer)
        q1 = robot.configuration(0.3 * np.ones(robot.nv))
        scene.place(q1, q1)
        browser.open(server.web_url)
        _wait_for_scene(browser, models)
        matrix = f'JSON.stringify(viewer.scene_tree.find(["meshcat", "robot", "visuals", "{name}"]).object.matrix)'
        browser.js(f"window.first_matrix = {matrix}; return true;")
        shown = browser.screenshot()
        browser.js(SHOW_ROBOT, False)
        empty = browser.screenshot()
        browser.js(SHOW_ROBOT, True)
        assert _differing(shown, empty) > 0.001, robot.source.name  # the robot is on screen

        q2 = robot.configuration(-0.6 * np.ones(robot.nv))
        scene.place(q2, q2)
        browser.wait_for(f"return {matrix} != window.first_matrix;")
        moved = browser.screenshot()
        assert _differing(shown, moved) > 0.001, robot.source.name  # and it moves with the frames


@pytest.mark.browser
def test_html_replay_opens_offline_and_shows_the_run(browser, paper, tmp_path):
    recording = Recording()
    for t, q, qd in _ticks(paper, 2.0, dt=1 / 30):
        recording.add(t, q * 2, qd * 2)
    models = load_viewer_models(paper)
    replay = write_replay(tmp_path / "replay.html", models, recording)
    browser.open(replay.as_uri())
    _wait_for_scene(browser, models)
    assert browser.js("return performance.getEntriesByType('resource').length;") == 0  # nothing fetched
    assert browser.js("return viewer.animator.duration;") == pytest.approx(2.0)

    def at(time_s):
        browser.js("viewer.animator.pause(); viewer.animator.seek(arguments[0]);", time_s)
        return browser.screenshot()

    start, end = at(0.0), at(2.0)
    browser.js(SHOW_ROBOT, False)
    empty = browser.screenshot()
    assert _differing(start, empty) > 0.001  # the robot is on screen
    assert _differing(start, end) > 0.001  # and the replay moves it
    visible = ('return Object.values(viewer.scene_tree.find(["meshcat", "paths", "actual"]).children)'
               '.filter(c => c.object.visible).length;')
    browser.js(SHOW_ROBOT, True)
    at(1.0)
    halfway = browser.js(visible)
    at(2.0)
    assert 0 < halfway < browser.js(visible)  # the paths grow as the replay plays
