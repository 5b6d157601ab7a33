"""bench/targets.py, the issue-18 targets harness: its mechanisms only (no
timing).  The docs section between the markers is replaced and nothing
else of the page changes; a bench script that fails, prints no JSON or
lacks a figure gives "n/a: <why>" rows and the run goes on; the printed
text of bench_ros.py / bench_startup.py is read into the documents their
``--json`` is expected to print."""

from __future__ import annotations

import argparse
import importlib.util
import sys
import textwrap

import pytest

from conftest import REPO


@pytest.fixture(scope="module")
def targets():
    spec = importlib.util.spec_from_file_location("bench_targets", REPO / "bench" / "targets.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["bench_targets"] = mod
    spec.loader.exec_module(mod)
    return mod


def test_rewrite_replaces_only_the_marked_section(targets):
    page = ("# Performance\n\nintro | with a table\n\n## Real-time targets\n\n"
            f"{targets.BEGIN}\nold table\n| a | b |\n{targets.END}\n\n## Next\n\nkept text\n")
    new = f"{targets.BEGIN}\nnew figures\n{targets.END}"
    out = targets.rewrite(page, new)
    assert "old table" not in out and "new figures" in out
    before, after = page.split(targets.BEGIN)[0], page.split(targets.END)[1]
    assert out == before + new + after
    # idempotent: a second rewrite with the same section changes nothing
    assert targets.rewrite(out, new) == out


def test_rewrite_without_markers_refuses(targets):
    with pytest.raises(ValueError):
        targets.rewrite("# Performance\nno markers\n", "x")
    with pytest.raises(ValueError):
        targets.rewrite(f"{targets.END}\n{targets.BEGIN}\n", "x")


def test_the_page_has_the_markers_once(targets):
    text = (REPO / "docs" / "performance.md").read_text()
    assert text.count(targets.BEGIN) == 1 and text.count(targets.END) == 1
    assert text.index(targets.BEGIN) < text.index(targets.END)


def _args(**kw):
    a = dict(only=["table1", "growth", "airtangent", "sharpy"], quick=True, repeat=1,
             cpu_time=False, sharpy=None)
    a.update(kw)
    return argparse.Namespace(**a)


def test_missing_figures_are_na_and_the_run_goes_on(targets, tmp_path, monkeypatch):
    """Fake bench scripts: bench.py prints rows without the 200-element one,
    bench_aero.py fails; the table says n/a with the reason, the figures
    that were printed are kept, and nothing raises."""
    bench = tmp_path / "bench"
    bench.mkdir()
    (bench / "bench.py").write_text(textwrap.dedent("""
        import json, sys
        print("some text first")
        rows = [dict(n=20, step1=4e-5, step25=5e-5, rtf25=50.0),
                dict(n=50, step1=1e-4, step25=1.2e-4, rtf25=20.0),
                dict(n=100, step1=2e-4, step25=2.4e-4, rtf25=10.0)]
        print(json.dumps(dict(machine={}, rows=rows)))
    """))
    (bench / "bench_aero.py").write_text("import sys\nsys.exit('no flying wing here')\n")
    (bench / "bench_sharpy.py").write_text("print('{\"sharpy\": []}')\n")   # not run: no SHARPy
    monkeypatch.setattr(targets, "HERE", str(bench))
    monkeypatch.delenv("SHARPY_DIR", raising=False)
    a = _args()
    res = targets.measure(a, str(tmp_path), "abc1234")
    rows = {r[0]: r for r in targets.table(res, a.only, "t", "r")}
    step = rows["Table 1 beam, 20 elements, dt 1 ms: time per step"]
    assert step[1] == "0.04 ms" and step[4] == "yes"
    rtf = rows["200 elements, dt 2.5 ms: real-time factor"]
    assert rtf[1].startswith("n/a") and rtf[4] == ""
    expo = rows["cost exponent over 50-400 elements"]
    assert expo[1] == "1" and expo[4] == "yes"         # two points, slope exactly 1
    tangent = rows["flying wing: one tangent refresh"]
    assert tangent[1].startswith("n/a: bench_aero.py exited 1") and tangent[2].startswith("n/a")
    sharpy = rows["SHARPy 2.4 per step / ours (Table 1 beam, 20 elements)"]
    assert "SHARPy absent" in sharpy[1]
    page = f"# P\n\n{targets.BEGIN}\nold\n{targets.END}\ntail\n"
    sec = targets.section(list(rows.values()), res, "t", "r", "a machine", "cmd", "today")
    out = targets.rewrite(page, sec)
    assert "n/a: bench_aero.py exited 1" in out and out.endswith(f"{targets.END}\ntail\n")
    assert str(tmp_path) not in out                     # no machine paths on the page


def test_absent_script_is_na(targets, tmp_path, monkeypatch):
    monkeypatch.setattr(targets, "HERE", str(tmp_path))
    a = _args(only=["free100"])
    res = targets.measure(a, str(tmp_path), "abc1234")
    rows = targets.table(res, a.only, "t", "r")
    assert [r[1] for r in rows] == ["n/a: bench/bench_free_node.py not in this checkout"] * 2


ROS_TEXT = """\
bench_ros: machine; ROS_DOMAIN_ID 48, logs in /tmp/x
one wing_node: hale_wing_flight.yaml (air loads), rate_hz 1000, dt 0.001 s, 3 s simulated
 this checkout abc1234, quiet:
  wing_node: 3000 ticks, simulated 3.00 s in 4.10 s wall (start-up included); overruns 3 (0.10 % of ticks), skipped periods 2
      tick time median 0.500 p99 0.900 max 3.10 ms; solver per tick median 0.400 p99 0.800 max 3.00 ms (period 1.0 ms)
 reference /tmp/ref 80c9aa2, quiet:
  wing_node: 3000 ticks, simulated 3.00 s in 6.00 s wall (start-up included); overruns 900 (30.00 % of ticks), skipped periods 500
      tick time median 0.900 p99 2.300 max 35.00 ms; solver per tick median 0.700 p99 1.900 max 35.00 ms (period 1.0 ms)
 this checkout abc1234, one busy process beside:
  wing_node: no summary (see /tmp/x/wing_node.log)
one node, hale_aircraft.yaml: rate_hz 250, dt 0.004 s, 3 s simulated, start_static
 this checkout abc1234, quiet:
  /aircraft: 750 ticks, simulated 3.00 s in 3.50 s wall (start-up included); overruns 0 (0.00 % of ticks), skipped periods 0
      tick time median 1.000 p99 1.800 max 2.50 ms; solver per tick median 0.800 p99 1.500 max 2.40 ms (period 4.0 ms)
"""


def test_ros_text_is_read_into_runs(targets):
    doc = targets.parse_ros_text(ROS_TEXT)
    assert [(r["part"], r["checkout"], r["busy"], len(r["nodes"])) for r in doc["runs"]] == [
        ("one", "this", False, 1), ("one", "reference", False, 1), ("one", "this", True, 0),
        ("aircraft", "this", False, 1)]
    notes = []
    fig = targets.ros_from_doc(doc, notes)
    assert fig["this"] == {"wing1k_overruns": 0.1, "aircraft250_overruns": 0.0,
                           "aircraft250_p99": 1.8,
                           "wing1k_busy_overruns": "n/a: no node summary (see bench_ros.py's log)"}
    assert fig["ref"] == {"wing1k_overruns": 30.0}
    assert any("no node summary" in n for n in notes)       # the busy run: n/a, not a crash


STARTUP_TEXT = """\
this revision, shipped cache: pip install 40.0 s
previous revision 80c9aa2: pip install 10.0 s
this revision, shipped cache: wing_node, default wing, 5 s simulated, empty user cache at the first launch
  launch 1: first strain message 2.10 s after launch; tick median 0.40 ms, max 1.0 ms (2.5x the median), p99 0.70 ms; 500 ticks in 5.5 s wall; numba kernels: shipped
previous revision 80c9aa2: wing_node, default wing, 5 s simulated, empty user cache at the first launch
  launch 1: first strain message 30.00 s after launch; no exit summary (see /tmp/w/wing_node_0.log)
"""


def test_startup_text_is_read_into_installs(targets):
    doc = targets.parse_startup_text(STARTUP_TEXT)
    assert [i["key"] for i in doc["installs"]] == ["cache", "base"]
    notes = []
    fig = targets.startup_from_doc(doc, notes)
    assert fig["this"] == {"startup_first": 2.1, "startup_maxratio": 2.5}
    assert fig["ref"] == {"startup_first": 30.0,
                          "startup_maxratio": "n/a: no exit summary of the first launch"}


def test_write_regenerates_the_section_end_to_end(targets, tmp_path, monkeypatch, capsys):
    """main() with --reference and --write on a copy of a page: the fake
    bench.py's figure lands in the table of the section, the rest of the
    page is byte for byte what it was."""
    bench = tmp_path / "bench"
    bench.mkdir()
    (bench / "bench.py").write_text(
        "import json\nprint(json.dumps(dict(rows=[dict(n=20, step1=8e-5)])))\n")
    monkeypatch.setattr(targets, "HERE", str(bench))
    page = tmp_path / "performance.md"
    head, tail = "# Performance\n\n## Real-time targets\n\n", "\n\n## Growth\n\nkept | as is\n"
    page.write_text(f"{head}{targets.BEGIN}\nhand-written\n{targets.END}{tail}")
    ref = tmp_path / "ref"
    ref.mkdir()
    assert targets.main(["--only", "table1", "--quick", "--reference", str(ref),
                         "--write", str(page)]) == 0
    out = page.read_text()
    assert out.startswith(head + targets.BEGIN) and out.endswith(targets.END + tail)
    assert "hand-written" not in out
    row = next(ln for ln in out.splitlines() if ln.startswith("| Table 1 beam"))
    assert row.split(" | ")[1:] == ["0.08 ms", "0.08 ms", "<= 0.05 ms", "no |"]
    assert "Table 1 beam" in capsys.readouterr().out


def test_sharpy_ratio_from_a_fake_peer(targets, tmp_path, monkeypatch):
    """With a SHARPy tree present the row is the xbeam-call ratio of the
    20-element case (wall time; CPU time with --cpu-time)."""
    bench = tmp_path / "bench"
    bench.mkdir()
    (bench / "bench_sharpy.py").write_text(textwrap.dedent("""
        import json
        case = dict(elements=20, ratio_xbeam_dead=160.0, ratio_xbeam_dead_cpu=170.0,
                    ratio_dead=200.0)
        print(json.dumps(dict(ours_dead_ms=0.04, sharpy=[dict(case, elements=10), case])))
    """))
    lib = tmp_path / "sharpy" / "lib" / "xbeam" / "lib"
    lib.mkdir(parents=True)
    (lib / "libxbeam.so").write_bytes(b"")
    monkeypatch.setattr(targets, "HERE", str(bench))
    for cpu, want in ((False, "160x"), (True, "170x")):
        a = _args(only=["sharpy"], sharpy=str(tmp_path / "sharpy"), cpu_time=cpu)
        res = targets.measure(a, str(tmp_path), "abc1234")
        (row,) = targets.table(res, a.only, "t", "r")
        assert row[1:] == (want, want, ">= 150x", "yes")
