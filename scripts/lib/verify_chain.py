"""Run the chain cases (§5.2) and check each against the paper's regime; exit non-zero if any
regime is wrong. Usage: verify_chain.py [--coarse] [--t-end T] [--min-gap G] [--ranks N]
[--stokes-method M] [--classify-only] [MA ...]

--min-gap sets the held gap g* = contact.min_gap of every case run (the contact-range study);
its runs go to verify/chain/g<G>/ and its tables to verify/chain/results-g<G>.md and
regimes-g<G>.csv, so that they do not replace the shipped cases'. --stokes-method (e.g.
ring-schur) likewise goes to verify/chain/<M>/ and results-<M>.md, and --label L to
verify/chain/L/ and results-L.md (a re-check that must not replace the committed table)."""
import argparse
import csv
import json
import os
import re
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
from chains import REGIMES, classify, coarse_chain_text  # noqa: E402
from common import ROOT, load_average, markdown_table, run_case, write_csv  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--coarse", action="store_true", help="n = 80 (4 elements per diameter) instead of 136")
ap.add_argument("--t-end", type=float, default=40.0)
ap.add_argument("--min-gap", type=float, help="held gap g* for every case (default: the case's own)")
ap.add_argument("--ranks", type=int, default=2)
ap.add_argument("--stokes-method", help="solver.stokes_method of every case (default: the case's own)")
ap.add_argument("--label", help="name of a re-check: runs in verify/chain/<L>/, tables results-<L>.md")
ap.add_argument("--classify-only", action="store_true",
                help="check the finished runs in verify/chain[/g<G>]/ma<MA>/ again instead of running them")
ap.add_argument("mason", nargs="*", default=list(REGIMES))
args = ap.parse_args()

# The runs of a --min-gap study go to verify/chain/g<G>/; the tables (kept in git) beside the others.
tag = f"-g{args.min_gap:g}" if args.min_gap is not None else ""
tag += f"-{args.stokes_method}" if args.stokes_method else ""
tag += f"-{args.label}" if args.label else ""
table_root = os.path.join(ROOT, "verify", "chain")
out_root = os.path.join(table_root, tag[1:])
os.makedirs(out_root, exist_ok=True)
rows, failed = [], []
print(f"load average {load_average()}")
for ma in args.mason:
    text = open(os.path.join(ROOT, "cases", f"chain-ma{ma}.toml")).read()
    if args.coarse:
        text = coarse_chain_text(text)
    text = text.replace("t_end = 40.0", f"t_end = {args.t_end}")
    if args.min_gap is not None:
        text, found = re.subn(r"(?m)^min_gap = .*$", f"min_gap = {args.min_gap}", text)
        if not found:
            sys.exit(f"cases/chain-ma{ma}.toml has no `min_gap = ` line for --min-gap to replace")
    if args.stokes_method:
        text = text.rstrip() + f'\n[solver]\nstokes_method = "{args.stokes_method}"\n'
    if args.classify_only:
        out = os.path.join(out_root, f"ma{ma}")
        with open(os.path.join(out, "run.json")) as f:
            wall = json.load(f)["wall_s"]
    else:
        start = time.time()
        info, out = run_case(text, ranks=args.ranks, workdir=out_root, name=f"ma{ma}")
        wall = time.time() - start
    s = classify(out)
    want, check = REGIMES.get(ma, ("(no regime check)", lambda s: True))
    ok = check(s)
    failed += [] if ok else [ma]
    rows.append((ma, want, s["max_chains"], s["final_chains"], s["reformed"], f"{s['rotation_deg']:.0f}",
                 f"{s['displacement_over_a']:.2f}", f"{s['min_gap']:.2e}", s["loose"]["max_chains"],
                 f"{100 * s['loose']['one_chain_fraction']:.0f}", s["multi"]["max"], s["multi"]["late_mode"],
                 " ".join(map(str, s["multi"]["final_sizes"])), f"{wall:.0f}", "ok" if ok else "WRONG"))
    print(rows[-1], flush=True)
header = ["Ma", "paper", "max chains", "final chains", "re-formed", "rotation of P1 [deg]",
          "P1 displacement [a]", "min gap", "max chains (gaps < a)", "one chain [% of time] (gaps < a)",
          "max chains of >= 2", "chains of >= 2, most often in the 2nd half", "final piece sizes",
          "wall [s]", "regime"]
gap = f", g* = {args.min_gap}" if args.min_gap is not None else ""
gap += f", {args.stokes_method}" if args.stokes_method else ""
title = f"# Chain regimes (mesh {'n = 80' if args.coarse else 'n = 136'}, t* = {args.t_end}{gap}, {args.ranks} ranks)"
csv_path, md_path = (os.path.join(table_root, f"{stem}{tag}.{ext}") for stem, ext in (("regimes", "csv"), ("results", "md")))
# A run of some Mason numbers keeps the other rows of a table made with the same settings.
if os.path.exists(md_path) and os.path.exists(csv_path) and open(md_path).readline().strip() == title:
    with open(csv_path, newline="") as f:
        kept = [tuple(r) for r in list(csv.reader(f))[1:] if r and r[0] not in args.mason]
    rows = sorted(rows + kept, key=lambda r: float(r[0]))
table = markdown_table(header, rows)
print(table)
write_csv(csv_path, header, rows)
with open(md_path, "w") as f:
    f.write(f"{title}\n\n{table}\n")
sys.exit(f"wrong regime for Ma = {failed}" if failed else 0)
