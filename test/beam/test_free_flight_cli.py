"""``strainbeam transient`` and ``strainbeam modes`` of a free model (issue 17):
the body and momentum columns, the rigid-body modes apart."""

import csv
import io
import json

import numpy as np
import yaml

from strainbeam_ros.cli import main

SEC = dict(mass_per_length=0.5, inertia=dict(xx=2e-6, yy=1e-6, zz=1e-6),
           stiffness=dict(EA=1e5, GJ=10.0, EIy=2.0, EIz=200.0))
MODEL = dict(members=[dict(name="right", length=1.0, elements=6, section=SEC,
                           root=dict(axes=[[0, 1, 0], [-1, 0, 0], [0, 0, 1]])),
                      dict(name="left", length=1.0, elements=6, section=SEC,
                           root=dict(axes=[[0, -1, 0], [1, 0, 0], [0, 0, 1]]))],
             body=dict(mass=1.0), free_flight=dict(initial=dict(position=[0, 0, 10.0])))

BODY_COLS = ["body.x", "body.y", "body.z", "body.qw", "body.qx", "body.qy", "body.qz",
             "body.vx", "body.vy", "body.vz", "body.wx", "body.wy", "body.wz",
             "momentum.px", "momentum.py", "momentum.pz", "momentum.hx", "momentum.hy",
             "momentum.hz"]


def write(tmp_path, name, data):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


def test_transient_body_columns(tmp_path, capsys):
    """Free fall (ENU default gravity): body.z = 10 - g t^2/2 and
    momentum.pz = -m_total g t (Newton, exact for the scheme's constant
    acceleration; 1e-8 is the CSV's 10 significant digits)."""
    model = write(tmp_path, "free.yaml", MODEL)
    out = tmp_path / "out.csv"
    # no --loads: gravity and the free flight are in the model file
    code = main(["transient", str(model), "--duration", "0.1",
                 "--dt", "0.01", "--csv", str(out), "--quiet"])
    capsys.readouterr()
    assert code == 0
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    assert all(c in rows[0] for c in BODY_COLS)
    last = rows[-1]
    t = float(last["t"])
    assert abs(float(last["body.z"]) - (10.0 - 0.5 * 9.81 * t * t)) < 1e-8
    m_total = 1.0 + 0.5 * 2.0
    assert abs(float(last["momentum.pz"]) + m_total * 9.81 * t) < 1e-8
    assert abs(float(last["body.qw"]) - 1.0) < 1e-12


def test_modes_rigid_body_modes_json(tmp_path, capsys):
    """Massless hub: a free-free uniform beam of length 2 m."""
    model = write(tmp_path, "free.yaml", {k: v for k, v in MODEL.items() if k != "body"})
    code = main(["modes", str(model), "--json", "--count", "3"])
    out, _ = capsys.readouterr()
    assert code == 0
    doc = json.loads(out)
    rigid = doc["rigid_body_modes"]
    assert len(rigid) == 6
    f = np.array(doc["frequencies_hz"])
    # the shape of ``modes --trim``'s list: {eigenvalue [re, im] 1/s, frequency_hz
    # = |im| / 2 pi >= 0}; zero up to round-off (|lambda| well below the elastic)
    for m in rigid:
        assert set(m) == {"eigenvalue", "frequency_hz"} and m["frequency_hz"] >= 0.0
        assert abs(m["frequency_hz"] - abs(m["eigenvalue"][1]) / (2 * np.pi)) \
            <= 1e-11 * m["frequency_hz"]                 # 12 digits printed
        assert abs(complex(*m["eigenvalue"])) / (2 * np.pi) < 1e-2 * f[0]
    # first free-free flap mode, beta L = 4.7300 (Blevins): the O(ds^2) error at 6
    # elements per member is 5e-3 (test_free_flight.py shows the convergence)
    ref = 4.73004074 ** 2 * np.sqrt(2.0 / (0.5 * 2.0 ** 4)) / (2 * np.pi)
    assert abs(f[0] / ref - 1) < 1e-2
    code = main(["modes", str(model), "--count", "3"])
    out, _ = capsys.readouterr()
    assert "6 rigid-body modes" in out
