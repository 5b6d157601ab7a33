#!/usr/bin/env python3
"""Serve the demo recording in rerun's web viewer and take a headless
screenshot of it (docs/viewer.png, the README's viewer picture).

    python scripts/viewer_screenshot.py                 # out/demo.rrd -> docs/viewer.png
    python scripts/viewer_screenshot.py --make          # write out/demo.rrd first, from Python
    python scripts/viewer_screenshot.py --rrd X.rrd --out shot.png --at 2.0 --wait 150

docs/viewer.png: ``bash scripts/demo.sh`` then ``--wait 150`` (a busy machine).

The recording is the one ``bash scripts/demo.sh`` writes (wing_node +
load_player on config/hale_wing.yaml, 1 g static start, 20 N sin(1 t) at
the tip, 10 s; 13 s of node time).  ``--make`` writes an equivalent one
without ROS: the same model, loads and start, stepped by ``Transient`` at
the node's 100 Hz through ``RerunMirror`` (about 10 s instead of 15 s and
no DDS).

How: the recording and a blueprint for the shot (the mirror's default
layout plus a time panel looping over +-0.1 s around ``--at``, which holds
the time cursor there) are served over HTTP from 127.0.0.1 (a whole file
loads much faster than a gRPC stream: streamed through ``rerun
--web-viewer FILE.rrd`` the viewer stalled at 9.8 s of the 13 s here), the
web viewer's own files by ``rerun --web-viewer --bind 127.0.0.1``, and
Chromium opens both.  Everything stays on this machine: the servers bind
to 127.0.0.1, the analytics are off (``CI=true``), and Chromium resolves
no host name (``--host-resolver-rules``), so the page can reach 127.0.0.1
only.  Chromium renders WebGL in software (SwiftShader); the viewer needs
12-20 s to start and a minute or more to load the recording on a busy
machine, hence ``--wait`` (too short: the cursor has not reached ``--at``
yet, or arrows lag the surface).  A time selection past 2^32 ns (4.29 s)
landed at the wrong time in the 0.41 web viewer here, hence the warning
for ``--at`` above 4.2 s.

Needs (documentation only, not the test suite):
  * Chromium from the distribution:  apt-get update && apt-get install -y chromium
  * Python playwright (no browser download; it drives /usr/bin/chromium):
        pip install playwright
  * rerun-sdk 0.41 (its ``rerun`` command serves the web viewer).
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import quote

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

CHROMIUM_FLAGS = [
    "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    "--ignore-gpu-blocklist", "--no-sandbox",
    # loopback only: no host name resolves, so nothing outside 127.0.0.1 loads
    "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1",
    "--disable-background-networking", "--disable-component-update",
    "--disable-default-apps", "--disable-sync", "--no-first-run",
    "--metrics-recording-only", "--disable-domain-reliability",
]


def fail(msg, code=2):
    print(f"viewer_screenshot: {msg}", file=sys.stderr)
    sys.exit(code)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_listening(port, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with socket.socket() as s:
            s.settimeout(0.5)
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return True
        time.sleep(0.2)
    return False


def make_recording(path, duration=10.0, extra=3.0, rate=100.0):
    """The demo (scripts/demo.sh) without ROS: hale_wing at its 1 g
    equilibrium, the demo tip load for ``duration`` s, then ``extra`` s with
    no load (the node outlives the player by 3 s), logged at ``rate`` Hz."""
    import numpy as np

    from strainbeam_ros.beam.loads import LoadSet
    from strainbeam_ros.beam.outputs import gauge_matrix
    from strainbeam_ros.beam.static import solve_static
    from strainbeam_ros.beam.transient import Transient
    from strainbeam_ros.formats.load_file import load_loads
    from strainbeam_ros.formats.model_file import load_model
    from strainbeam_ros.viz.frame import MirrorFrame
    from strainbeam_ros.viz.rerun_mirror import RerunMirror

    model = load_model(REPO / "config" / "hale_wing.yaml")
    loads = load_loads(REPO / "config" / "demo_loads.yaml", model)
    sim = Transient(model, LoadSet(), rho_inf=0.9, eps=solve_static(model).eps)
    G = gauge_matrix(model)
    mirror = RerunMirror(model, "save", path=str(path), gauge_names=[g.name for g in model.gauges],
                         notes="**Demo**: 20 N sin(1 rad/s t) vertical tip force "
                               "(config/demo_loads.yaml) on the 1 g equilibrium, "
                               f"{duration:g} s, then {extra:g} s unloaded.")
    mirror.start_worker(max_queue=10 ** 6)
    dt = 1.0 / rate
    for k in range(int(round((duration + extra) * rate))):
        on = (k + 1) * dt <= duration
        sim.set_inputs(loads=loads if on else LoadSet())    # used by this step
        sim.step(dt)
        # what the node mirrors: the loads held at this tick, in N (body frame)
        pl = [(pl.node, np.asarray(pl.force, float) * pl.signal(sim.t), pl.follower)
              for pl in loads.point] if on else []
        mirror.submit(MirrorFrame(sim.t, sim.H.copy(), sim.eps.copy(), G @ sim.eps.ravel(), pl))
    mirror.close()
    if mirror.errors:
        fail(f"writing {path}: {mirror.errors[0]}")
    print(f"wrote {path} ({Path(path).stat().st_size / 1e6:.1f} MB)")


def shot_blueprint(path, at, half=0.1):
    """The mirror's default blueprint for the demo model, plus a time panel
    that loops over [at - half, at + half] s (the viewer's blueprint has no
    time cursor; a looped selection holds the cursor there), collapsed;
    saved as an .rbl for application id strainbeam_ros."""
    import tempfile

    import rerun.blueprint as rrb

    from strainbeam_ros.formats.model_file import load_model
    from strainbeam_ros.viz.rerun_mirror import RerunMirror

    model = load_model(REPO / "config" / "hale_wing.yaml")
    with tempfile.TemporaryDirectory() as tmp:   # the mirror needs a sink; discarded
        m = RerunMirror(model, "save", path=str(Path(tmp) / "probe.rrd"),
                        gauge_names=[g.name for g in model.gauges])
        ns = [int(round((at - half) * 1e9)), int(round((at + half) * 1e9))]
        # fast playback: the software-rendered viewer draws about one frame a
        # second while loading, and the cursor must first reach the selection
        tp = rrb.TimePanel(timeline="sim_time", state="collapsed", play_state="playing",
                           playback_speed=10.0,
                           loop_mode="selection",
                           time_selection=rrb.components.AbsoluteTimeRange(*ns))
        bp = m.blueprint(rrb, time_panel=tp)
        m.close()
    bp.save("strainbeam_ros", str(path))


def serve_folder(folder):
    """HTTP server on 127.0.0.1 (free port) for ``folder``, with the CORS
    header the viewer page (another port) needs to fetch from it; returns
    (server, port); runs in a daemon thread."""
    import functools
    import threading
    from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer

    class Handler(SimpleHTTPRequestHandler):
        def end_headers(self):
            self.send_header("Access-Control-Allow-Origin", "*")
            super().end_headers()

        def log_message(self, *args):
            pass

    srv = ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(Handler, directory=str(folder)))
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    return srv, srv.server_address[1]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rrd", default=str(REPO / "out" / "demo.rrd"), help="recording to show")
    ap.add_argument("--make", action="store_true",
                    help="write the recording first (from Python, no ROS)")
    ap.add_argument("--out", default=str(REPO / "docs" / "viewer.png"))
    ap.add_argument("--at", type=float, default=3.9,
                    help="sim_time to show [s] (default 3.9 s: the tip near its lowest, the "
                         "load pulling down)")
    ap.add_argument("--wait", type=float, default=90.0,
                    help="seconds to let the viewer load the recording [s]")
    ap.add_argument("--width", type=int, default=1600)
    ap.add_argument("--height", type=int, default=1000)
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    args = ap.parse_args(argv)

    if not Path(args.chromium).exists():
        fail(f"no Chromium at {args.chromium}; install the distribution's package:\n"
             f"    apt-get update && apt-get install -y chromium")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        fail("needs the Python package playwright (it drives the installed Chromium; "
             "no browser download):\n    pip install playwright")
    rerun_cli = Path(sys.executable).parent / "rerun"
    rerun_cli = str(rerun_cli) if rerun_cli.exists() else shutil.which("rerun")
    if not rerun_cli:
        fail("no `rerun` command (pip install 'rerun-sdk==0.41.*')")
    if args.at > 4.2:
        # seen here with the 0.41 web viewer: a time selection past 2^32 ns
        # (4.29 s) landed at the wrong time
        print("viewer_screenshot: warning: --at above 4.2 s may show another time",
              file=sys.stderr)

    rrd = Path(args.rrd).resolve()
    if args.make:
        rrd.parent.mkdir(parents=True, exist_ok=True)
        make_recording(rrd)
    if not rrd.exists():
        fail(f"{rrd} does not exist: run `bash scripts/demo.sh` or pass --make")

    import tempfile
    with tempfile.TemporaryDirectory() as folder:
        # the recording and the screenshot's blueprint, over HTTP: the viewer
        # loads a whole file much faster than a gRPC stream of it
        (Path(folder) / "recording.rrd").symlink_to(rrd)
        shot_blueprint(Path(folder) / "shot.rbl", args.at)
        http, http_port = serve_folder(folder)
        web_port, grpc_port = free_port(), free_port()
        env = dict(os.environ, CI="true")   # no analytics
        # the web viewer's own files (its gRPC server is unused, on loopback)
        server = subprocess.Popen(
            [rerun_cli, "--web-viewer", "--bind", "127.0.0.1", "--web-viewer-port",
             str(web_port), "--port", str(grpc_port)],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
        try:
            if not wait_listening(web_port, 30):
                fail("the rerun web viewer did not start: "
                     + (server.stderr.read(2000).decode(errors="replace")
                        if server.poll() is not None else "no answer"))
            base = f"http://127.0.0.1:{http_port}"
            url = (f"http://127.0.0.1:{web_port}/?url=" + quote(f"{base}/recording.rrd", safe="")
                   + "&url=" + quote(f"{base}/shot.rbl", safe=""))
            print(f"serving {rrd} at {url}")
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=args.chromium, headless=True,
                                            args=CHROMIUM_FLAGS)
                page = browser.new_page(viewport={"width": args.width, "height": args.height})
                page.goto(url)
                print(f"waiting {args.wait:g} s for the viewer to load the recording")
                page.wait_for_timeout(args.wait * 1000)
                out = Path(args.out)
                out.parent.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=str(out))
                browser.close()
            print(f"wrote {out} (sim_time {args.at:g} s)")
        finally:
            http.shutdown()
            # stop the server we started (its own process group), by its PID
            try:
                os.killpg(server.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
            try:
                server.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(server.pid, signal.SIGKILL)
    return 0


if __name__ == "__main__":
    sys.exit(main())
