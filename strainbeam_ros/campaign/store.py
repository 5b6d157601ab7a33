"""The results folder of a campaign: a journal that survives a kill, the
Parquet table, the per-case series.

``DIR/campaign.json``  what the campaign was (its fingerprint: a resume
                       must be of the same campaign), the case ids in order.
``DIR/journal.jsonl``  one JSON line per finished case (ok or failed),
                       flushed and fsync'ed as the case finishes, after its
                       series file: a killed driver or worker loses no
                       finished case (a line cut by a kill is dropped).
                       Floats are written by repr, so they read back bit
                       for bit.
``DIR/results.parquet`` the table: one row per finished case in campaign
                       order (rewritten atomically every few seconds and at
                       the end, so it is the same whatever order the cases
                       finished in).
``DIR/series/<case>.parquet`` the sampled time series of a case (column
                       ``t`` [s] and one per quantity).
"""

from __future__ import annotations

import hashlib
import json
import os
import re

import numpy as np

from ..errors import ModelError

__all__ = ["Store", "fingerprint", "series_file", "read_results", "RECORD_COLUMNS"]

RECORD_COLUMNS = ("case", "status", "error", "wall_s", "worker")


def fingerprint(camp, cases) -> str:
    """sha256 of everything a case's result depends on."""
    doc = {"model": camp.model_doc, "loads": camp.loads_doc, "analysis": camp.analysis,
           "cases": [[c.id, c.values, c.overrides] for c in cases],
           "gust": None if camp.gust is None else vars(camp.gust),
           "seed": camp.turbulence_seed, "stations": camp.stations, "gauges": camp.gauges,
           "series": [camp.series, camp.series_every]}
    text = json.dumps(doc, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def series_file(case_id: str) -> str:
    """File name of a case's series: the id made safe, plus a short hash
    (two ids never share a file)."""
    safe = re.sub(r"[^A-Za-z0-9_.=+-]", "_", case_id)[:80]
    return f"{safe}-{hashlib.sha1(case_id.encode()).hexdigest()[:8]}.parquet"


def _write_parquet(table, path):
    import pyarrow.parquet as pq
    tmp = path + ".tmp"
    pq.write_table(table, tmp)
    os.replace(tmp, path)


class Store:
    """Results folder ``out`` of the campaign with ``cases``.  ``resume``:
    reopen a folder of the same campaign (else the folder must not hold
    one)."""

    def __init__(self, out, camp, cases, resume=False):
        self.out = str(out)
        self.camp, self.cases = camp, cases
        self.order = {c.id: c.index for c in cases}
        self.axis_names = [a.name for a in camp.axes]
        self.values_of = {c.id: c.values for c in cases}
        self.fp = fingerprint(camp, cases)
        os.makedirs(self.out, exist_ok=True)
        self.meta = os.path.join(self.out, "campaign.json")
        self.journal = os.path.join(self.out, "journal.jsonl")
        self.records = {}
        if os.path.exists(self.meta):
            if not resume:
                raise ModelError(self.out, "<folder>", "already holds a campaign's results: "
                                 "use --resume to finish it, or another --out folder")
            with open(self.meta, encoding="utf-8") as fh:
                old = json.load(fh)
            if old.get("fingerprint") != self.fp:
                raise ModelError(self.out, "<folder>", "holds the results of a different "
                                 "campaign (the campaign file, its model, loads or cases "
                                 "changed): use another --out folder")
            self._read_journal()
        else:
            with open(self.meta + ".tmp", "w", encoding="utf-8") as fh:
                json.dump({"fingerprint": self.fp, "campaign": camp.source,
                           "model": camp.model_path, "loads": camp.loads_path,
                           "analysis": camp.analysis, "axes": self.axis_names,
                           "cases": [c.id for c in cases]}, fh, indent=1)
            os.replace(self.meta + ".tmp", self.meta)
        if camp.series:
            os.makedirs(os.path.join(self.out, "series"), exist_ok=True)
        self._fh = open(self.journal, "a", encoding="utf-8")

    def _read_journal(self):
        if not os.path.exists(self.journal):
            return
        with open(self.journal, "rb") as fh:
            data = fh.read()
        good = data[:data.rfind(b"\n") + 1]      # a line cut by a kill is dropped
        if len(good) != len(data):
            with open(self.journal, "r+b") as fh:
                fh.truncate(len(good))
        for line in good.decode("utf-8").splitlines():
            if line.strip():
                rec = json.loads(line)
                if rec["case"] in self.order:
                    self.records[rec["case"]] = rec

    @property
    def done(self) -> set:
        return set(self.records)

    def add(self, rec):
        """Record a finished case: its series file first, then its journal
        line (flushed to disk)."""
        series = rec.pop("series", None)
        if series is not None:
            import pyarrow as pa
            table = pa.table({k: np.asarray(v, float) for k, v in series.items()})
            _write_parquet(table, os.path.join(self.out, "series", series_file(rec["case"])))
        rec.pop("index", None)
        self._fh.write(json.dumps(rec, allow_nan=True) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self.records[rec["case"]] = rec

    def write_results(self):
        """Rewrite DIR/results.parquet from every finished case."""
        import pyarrow as pa
        recs = sorted(self.records.values(), key=lambda r: self.order[r["case"]])
        qcols = []
        seen = set()
        for r in recs:
            for k in r["values"]:
                if k not in seen:
                    seen.add(k)
                    qcols.append(k)
        cols = {"case": [r["case"] for r in recs]}
        for a in self.axis_names:
            vals = [self.values_of[r["case"]].get(a) for r in recs]
            if any(isinstance(v, (list, dict)) for v in vals):
                vals = [None if v is None else json.dumps(v) for v in vals]
            elif any(isinstance(v, str) for v in vals) and \
                    not all(isinstance(v, str) or v is None for v in vals):
                vals = [None if v is None else str(v) for v in vals]
            cols[a] = vals
        cols["status"] = [r["status"] for r in recs]
        cols["error"] = [r["error"] for r in recs]
        cols["wall_s"] = pa.array([r["wall_s"] for r in recs], pa.float64())
        cols["worker"] = [r["worker"] for r in recs]
        for q in qcols:
            cols[q] = pa.array([r["values"].get(q, np.nan) for r in recs], pa.float64())
        _write_parquet(pa.table(cols), os.path.join(self.out, "results.parquet"))

    def close(self):
        try:
            self._fh.close()
        except OSError:
            pass


def read_results(out) -> dict:
    """DIR/results.parquet as {column: list}."""
    import pyarrow.parquet as pq
    path = os.path.join(str(out), "results.parquet")
    if not os.path.exists(path):
        raise ModelError(str(out), "results.parquet", "no results table here (run "
                                                      "'strainbeam campaign' with --out first)")
    return pq.read_table(path).to_pydict()
