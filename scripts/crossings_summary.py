"""Summarise the CSVs of ``crossings_table.py`` into the markdown table of the README's
Guarantees (one row per (p0, zeta); medians over seeds)."""
import csv
import math
import sys
from pathlib import Path

import numpy as np


def load(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def main(folder):
    folder = Path(folder)
    runs = {p.stem.replace("crossings_", ""): load(p)
            for p in sorted(folder.glob("crossings_*.csv"))}
    keys = sorted({(float(r["p0"]), float(r["zeta"])) for rows in runs.values() for r in rows})

    def pick(tag, key, field):
        return [float(r[field]) for r in runs.get(tag, [])
                if (float(r["p0"]), float(r["zeta"])) == key]

    def stops(tag, key):
        t = pick(tag, key, "stop_t")
        done = sum(math.isnan(x) for x in t)
        early = sorted(x for x in t if not math.isnan(x))
        return f"{done}/{len(t)}" + (f" (stops at t = {', '.join(f'{x:.0f}' for x in early)})"
                                     if early else "")

    print("| p0 | zeta | old core: snapshots with a crossing | raise: runs reaching t = 50 | "
          "collapse: runs reaching t = 50 | T1 flicker (raise / collapse / collapse, l' = 0.02) |")
    print("|---|---|---|---|---|---|")
    for key in keys:
        old = pick("old", key, "crossed")
        fl = [np.nanmedian(pick(tag, key, "flicker")) if pick(tag, key, "flicker") else math.nan
              for tag in ("raise_lnew0.001", "collapse_lnew0.001", "collapse_lnew0.02")]
        print(f"| {key[0]} | {key[1]} | {np.mean(old):.0%} | {stops('raise_lnew0.001', key)} | "
              f"{stops('collapse_lnew0.001', key)} | "
              f"{' / '.join('n/a' if math.isnan(x) else f'{x:.2f}' for x in fl)} |")


if __name__ == "__main__":
    main(sys.argv[1])
