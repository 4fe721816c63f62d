#!/usr/bin/env python3
"""A replay's tau_sh per sigma_sh (ascending), "nan" where the analysis excluded the point, then "settled", or
"unsettled" when a point's preshear did not reach steady state (or no point was kept). Usage: replay_tau.py DIR.
Reads DIR/qc.csv (docs/results-format.md, "DIR/qc.csv"); the one reader of it for bench/diagnosis.sh and
bench/thesis-tables.sh."""
import csv
import sys

rows = sorted(csv.DictReader(open(sys.argv[1] + "/qc.csv")), key=lambda r: float(r["sigma_sh_Pa"]))
vals = ["%.1f" % float(r["tau_sh_Pa"]) if r["status"] == "kept" and r["tau_sh_Pa"] else "nan" for r in rows]
steady = all("preshear did not reach steady state" not in (r.get("reason") or "") for r in rows)
print(" ".join(vals) if rows else "-", "settled" if rows and steady and any(v != "nan" for v in vals) else "unsettled")
