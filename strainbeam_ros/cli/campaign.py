"""``strainbeam campaign`` and ``strainbeam envelope``: load campaigns on
Dask and their envelopes (docs/campaigns.md)."""

from __future__ import annotations

import math
import os
import sys
import time

from ._common import UsageError, isatty, positive_int, table


def add_parsers(sub) -> dict:
    """Register ``campaign`` and ``envelope``; returns {name: command function}."""
    c = sub.add_parser("campaign", help="run a load campaign (a matrix of cases) on Dask",
                       description="Run every case of CAMPAIGN.yaml on a Dask cluster (a "
                                   "LocalCluster of --workers processes by default, or the "
                                   "scheduler at --scheduler) into --out DIR: "
                                   "DIR/results.parquet, DIR/series/, DIR/journal.jsonl.")
    c.add_argument("campaign", metavar="CAMPAIGN", help="campaign file (YAML)")
    c.add_argument("--out", metavar="DIR", required=True, help="results folder")
    g = c.add_mutually_exclusive_group()
    g.add_argument("--scheduler", metavar="ADDRESS",
                   help="address of an existing Dask scheduler (tcp://host:8786)")
    g.add_argument("--workers", metavar="N", type=positive_int,
                   help="worker processes of the LocalCluster (default: the CPU count)")
    g.add_argument("--serial", action="store_true",
                   help="no Dask: run the cases one after the other in this process")
    c.add_argument("--resume", action="store_true",
                   help="finish the campaign in DIR: skip the cases it already recorded")
    c.add_argument("--keep-going", action="store_true",
                   help="record cases whose values the model or load file rejects as "
                        "failed and run the others (default: stop before running any)")
    c.add_argument("--dashboard", metavar="HOST:PORT", default="127.0.0.1:8787",
                   help="LocalCluster dashboard address (default 127.0.0.1:8787; "
                        "'none': no dashboard)")
    c.add_argument("--quiet", action="store_true", help="no progress bar")

    e = sub.add_parser("envelope", help="envelope table and correlated-load plots of a "
                                        "campaign",
                       description="The envelope (max and min of every quantity with the "
                                   "case and time) of the campaign results in DIR and, with "
                                   "--pairs, correlated-load (potato) plots as PNG.")
    e.add_argument("dir", metavar="DIR", help="results folder of 'strainbeam campaign'")
    e.add_argument("--station", metavar="S", help="only this station (default: all; the "
                                                  "plots: the first root station)")
    e.add_argument("--pairs", metavar="A:B,...",
                   help="quantity pairs to plot, e.g. My:Mx,My:Mz (case-insensitive)")
    e.add_argument("--plots", metavar="PLOTDIR",
                   help="folder of the PNG files (default: DIR)")
    e.add_argument("--csv", metavar="OUT", help="also write the envelope table as CSV")
    return {"campaign": cmd_campaign, "envelope": cmd_envelope}


class _Bar:
    """Cases done / failed, rate and ETA on a terminal stderr."""

    def __init__(self, stream, enabled):
        self.stream, self.enabled = stream, enabled
        self.t0 = time.monotonic()
        self.last = 0.0

    def update(self, done, failed, total, force=False):
        if not self.enabled:
            return
        now = time.monotonic()
        if not force and now - self.last < 0.2:
            return
        self.last = now
        el = now - self.t0
        rate = done / el if el > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else math.nan
        frac = done / total if total else 1.0
        bar = "#" * int(round(30 * frac)) + "-" * (30 - int(round(30 * frac)))
        eta_txt = f"ETA {eta:6.0f} s" if math.isfinite(eta) else "ETA      ? s"
        self.stream.write(f"\r[{bar}] {done}/{total} cases, {failed} failed, "
                          f"{3600 * rate:8.0f} cases/h, {eta_txt} ")
        self.stream.flush()

    def close(self):
        if self.enabled:
            self.stream.write("\n")


def cmd_campaign(args, out) -> int:
    from ..campaign.driver import run_campaign
    from ..campaign.spec import load_campaign

    camp = load_campaign(args.campaign)
    dash = None if str(args.dashboard).lower() == "none" else args.dashboard
    bar = _Bar(sys.stderr, not args.quiet and isatty(sys.stderr))

    def on_start(info):
        where = (f"Dask scheduler {info.get('scheduler', '')}, {info['workers']} workers"
                 if info["engine"] == "dask" else "serial, in this process")
        out.write(f"campaign {args.campaign}: {info['todo']} cases to run ({where})\n")
        if info.get("dashboard"):
            out.write(f"dashboard: {info['dashboard']}\n")
        out.flush()

    def on_result(rec, done, failed, total):
        bar.update(done, failed, total, force=done == total)
        if not bar.enabled and rec["status"] != "ok":
            sys.stderr.write(f"case {rec['case']} failed: {rec['error']}\n")

    try:
        s = run_campaign(camp, args.out, scheduler=args.scheduler, workers=args.workers,
                         resume=args.resume, keep_going=args.keep_going, dashboard=dash,
                         engine="serial" if args.serial else "dask", on_start=on_start,
                         on_result=on_result)
    finally:
        bar.close()
    out.write(f"{s.total} cases: {s.skipped} already done, {s.ok} ok and {s.failed} failed "
              f"in this run ({s.wall_s:.3g} s wall)\n"
              f"wrote {os.path.join(args.out, 'results.parquet')}\n")
    return 0


def cmd_envelope(args, out) -> int:
    from ..campaign.envelope import envelope, parse_pairs, potato_plot, stations_of
    from ..campaign.store import read_results

    res = read_results(args.dir)
    stations = stations_of(res)
    if args.station is not None and args.station not in stations:
        raise UsageError(f"envelope: no station '{args.station}' in {args.dir} (it has: "
                         f"{', '.join(stations)})")
    rows = envelope(res, args.station)
    n_ok = sum(1 for s in res["status"] if s == "ok")
    lines = [f"{args.dir}: {len(res['case'])} cases, {n_ok} ok", ""]
    lines.append(table(["quantity", "max", "case", "t [s]", "min", "case", "t [s]"],
                       [[r["quantity"], f"{r['max']:.6g}", r["case_max"], f"{r['t_max']:.4g}",
                         f"{r['min']:.6g}", r["case_min"], f"{r['t_min']:.4g}"]
                        for r in rows]))
    if args.csv:
        import csv
        with open(args.csv, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(["quantity", "max", "case_max", "t_max", "min", "case_min", "t_min"])
            for r in rows:
                w.writerow([r["quantity"], repr(r["max"]), r["case_max"], repr(r["t_max"]),
                            repr(r["min"]), r["case_min"], repr(r["t_min"])])
        lines.append(f"wrote {args.csv}")
    if args.pairs:
        st = args.station or next((s for s in stations if s.startswith("root.")),
                                  stations[0] if stations else None)
        if st is None:
            raise UsageError("envelope: the results have no stations to plot")
        pdir = args.plots or args.dir
        os.makedirs(pdir, exist_ok=True)
        for qa, qb in parse_pairs(args.pairs, st, res):
            png = os.path.join(pdir, f"potato_{qa}_{qb}.png".replace("/", "_"))
            info = potato_plot(args.dir, res, qa, qb, png)
            lines.append(f"wrote {png} ({info['points']} points, hull of "
                         f"{len(info['hull'])} vertices; critical cases: "
                         f"{', '.join(info['critical'])})")
    out.write("\n".join(lines) + "\n")
    return 0
