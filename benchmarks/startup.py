"""Per-process cost of each fswlog command, two installations side by side.

    python benchmarks/startup.py --a BASE/.venv/bin/fswlog --b .venv/bin/fswlog \\
        --rows 20000 --reps 5 --out startup.json

Every command is its own process (as a user runs it), so what a process pays before its
first sample (imports, loading numba's cached kernel) counts once per command. This
harness runs each command of the flow ``ingest → replay → report rmspe → export → info →
view --save`` on one synthetic log (``benchmarks/gen.py``, seeded) with installation A
and installation B, interleaved (A, B, B, A, …: each pair in alternating order, fresh
processes), and reports per command the median wall time and peak RSS (``wait4``) of
each, the ratio B/A and the seconds saved, and the same for CPU time (user + system, which
varies less than wall time on a shared machine). It also checks that A and B wrote the same
bytes (the outputs of every command, and ``report``'s and ``info``'s stdout); a
difference is reported, never hidden. ``--fswlog`` with one installation only measures
it alone.

Each command runs once untimed first, so the figures are those of a cached numba kernel
and of cached module bytecode (the normal case of an installation; a
``PYTHONDONTWRITEBYTECODE`` in the environment is unset for the children unless
``--no-bytecode`` is given: with it every process compiles fswlog's own modules from
source, about 0.5 s of an editable install's start-up). Time on a shared machine varies
from minute to minute; the pairs and medians are what make A and B comparable.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: name -> (arguments with {d} = the variant's folder, files the command writes)
COMMANDS: dict[str, tuple[list[str], list[str]]] = {
    "ingest": (["ingest", "{src}", "-o", "{d}/w.mcap", "--meta", "{toml}", "--force"],
               ["w.mcap"]),
    "replay": (["replay", "{d}/w.mcap", "-o", "{d}/w.replay.mcap", "--force"],
               ["w.replay.mcap"]),
    "report": (["report", "rmspe", "{d}/w.replay.mcap", "--format", "json"], []),
    "export": (["export", "{d}/w.replay.mcap", "-o", "{d}/w.csv", "--force"], ["w.csv"]),
    "info": (["info", "{d}/w.replay.mcap"], []),
    "view": (["view", "{d}/w.replay.mcap", "--save", "{d}/w.rrd", "--force"], []),
}


TIME = "/usr/bin/time"  # GNU time: the child's own peak RSS (a fork of this process
# would report this process's RSS as the child's peak)


class Runner:
    """Runs one fresh process under GNU ``time``: (wall s, CPU s, peak RSS bytes, stdout).
    CPU time (user + system) varies less than wall time on a shared machine."""

    def __init__(self, folder: Path, env: dict[str, str]) -> None:
        self.stats = folder / "time.txt"
        self.env = env

    def run(self, exe: str, args: list[str]) -> tuple[float, float, int, bytes]:
        t = time.perf_counter()
        proc = subprocess.run([TIME, "-o", str(self.stats), "-f", "%U %S %M", exe, *args],
                              capture_output=True, env=self.env)
        wall = time.perf_counter() - t
        if proc.returncode:
            raise SystemExit(f"{exe} {' '.join(args)} failed ({proc.returncode}): "
                             f"{proc.stderr.decode(errors='replace').strip()[-500:]}")
        user, system, kib = self.stats.read_text().split()[-3:]
        return wall, float(user) + float(system), int(kib) * 1024, proc.stdout


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--a", help="fswlog executable of installation A (the baseline)")
    ap.add_argument("--b", help="fswlog executable of installation B")
    ap.add_argument("--fswlog", help="measure one installation only")
    ap.add_argument("--rows", type=int, default=20000)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--commands", default=",".join(COMMANDS))
    ap.add_argument("--data", help="folder for the generated log (default: a temporary one)")
    ap.add_argument("--out", help="JSON file for the figures")
    ap.add_argument("--pandas", action="store_true",
                    help="also time pandas.read_csv of the log in each round (the issue's "
                         "comparator, in-process parse timed inside a fresh process) and "
                         "print ingest + replay + report against it")
    ap.add_argument("--no-bytecode", action="store_true",
                    help="keep PYTHONDONTWRITEBYTECODE if it is set (default: unset it for the "
                         "children, so Python caches compiled modules as in an installation "
                         "and the untimed first runs write them)")
    ns = ap.parse_args()
    variants = {"A": ns.a, "B": ns.b} if ns.fswlog is None else {"B": ns.fswlog}
    if any(v is None for v in variants.values()):
        ap.error("give --a and --b, or --fswlog")
    commands = [c.strip() for c in ns.commands.split(",") if c.strip()]
    unknown = set(commands) - set(COMMANDS)
    if unknown:
        ap.error(f"unknown commands: {', '.join(sorted(unknown))}")

    tmp = Path(ns.data) if ns.data else Path(tempfile.mkdtemp(prefix="fswlog-startup-"))
    tmp.mkdir(parents=True, exist_ok=True)
    src, toml = tmp / f"bench_{ns.rows}.csv", tmp / f"bench_{ns.rows}.toml"
    if not src.exists():  # in a child, so this process stays small
        subprocess.run([sys.executable, "-c", "import sys; sys.path.insert(0, sys.argv[1]); "
                        "import gen, pathlib; gen.write_weld_files(int(sys.argv[2]), "
                        "pathlib.Path(sys.argv[3]), sys.argv[4])", str(HERE), str(ns.rows),
                        str(tmp), f"bench_{ns.rows}"], check=True)
    folders = {k: tmp / f"out_{k}" for k in variants}
    for d in folders.values():
        d.mkdir(exist_ok=True)
    env = dict(os.environ)
    bytecode = not (ns.no_bytecode and env.get("PYTHONDONTWRITEBYTECODE"))
    if bytecode:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
    runner = Runner(tmp, env)

    def args_of(cmd: str, v: str) -> list[str]:
        return [a.format(src=src, toml=toml, d=folders[v]) for a in COMMANDS[cmd][0]]

    # untimed: each installation's outputs exist, its numba cache is warm and (unless
    # --no-bytecode) every module it imports has its compiled bytecode cached
    for v, exe in variants.items():
        for cmd in ("ingest", "replay", *commands):
            runner.run(exe, args_of(cmd, v))

    times: dict[str, dict[str, list[float]]] = {c: {v: [] for v in variants} for c in commands}
    cpu: dict[str, dict[str, list[float]]] = {c: {v: [] for v in variants} for c in commands}
    rss: dict[str, dict[str, list[int]]] = {c: {v: [] for v in variants} for c in commands}
    digests: dict[str, dict[str, set[str]]] = {c: {v: set() for v in variants} for c in commands}
    order = list(variants)
    parse: list[float] = []
    for rep in range(ns.reps):
        for cmd in commands:
            for v in (order if rep % 2 == 0 else order[::-1]):
                wall, cpu_s, peak, out = runner.run(variants[v], args_of(cmd, v))
                times[cmd][v].append(wall)
                cpu[cmd][v].append(cpu_s)
                rss[cmd][v].append(peak)
                parts = [out if cmd in ("report", "info") else b""]
                parts += [(folders[v] / f).read_bytes() for f in COMMANDS[cmd][1]]
                text = b"".join(parts).replace(str(folders[v]).encode(), b"<d>")
                digests[cmd][v].add(_digest(text))
        if ns.pandas:
            code = ("import sys, time, pandas; t = time.perf_counter(); "
                    "pandas.read_csv(sys.argv[1], comment='#'); print(time.perf_counter() - t)")
            proc = subprocess.run([sys.executable, "-c", code, str(src)], capture_output=True,
                                  check=True, env=env)
            parse.append(float(proc.stdout))
        print(f"rep {rep + 1}/{ns.reps} done", file=sys.stderr)

    doc: dict[str, object] = {"rows": ns.rows, "reps": ns.reps, "variants": variants,
                              "bytecode_cache": bytecode,
                              "machine": os.uname().machine,
                              "cpus": os.cpu_count(), "date": time.strftime("%Y-%m-%d %H:%M"),
                              "commands": {}}
    print(f"{ns.rows} rows, {ns.reps} fresh processes per command and installation "
          f"(medians), bytecode cache {'on' if bytecode else 'off'}")
    head = f"{'command':8s}" + "".join(f"  {v + ' wall':>7s}" for v in variants)
    head += "".join(f"  {v + ' CPU':>7s}" for v in variants)
    head += "".join(f"  {v + ' MiB':>6s}" for v in variants)
    if len(variants) == 2:
        head += f"  {'wall B/A':>8s}  {'CPU B/A':>7s}  {'CPU saved':>9s}  same bytes"
    print(head)
    for cmd in commands:
        med = {v: statistics.median(times[cmd][v]) for v in variants}
        mcpu = {v: statistics.median(cpu[cmd][v]) for v in variants}
        peak = {v: statistics.median(rss[cmd][v]) / 2 ** 20 for v in variants}
        entry = {"wall_s": times[cmd], "cpu_s": cpu[cmd], "median_wall_s": med,
                 "median_cpu_s": mcpu, "peak_rss_mib": peak,
                 "digests": {v: sorted(d) for v, d in digests[cmd].items()}}
        line = f"{cmd:8s}" + "".join(f"  {med[v]:7.3f}" for v in variants)
        line += "".join(f"  {mcpu[v]:7.3f}" for v in variants)
        line += "".join(f"  {peak[v]:6.0f}" for v in variants)
        if len(variants) == 2:
            # view: its .rrd carries a fresh recording id, so only its run is compared
            same = digests[cmd]["A"] == digests[cmd]["B"] and len(digests[cmd]["A"]) == 1
            entry.update(wall_ratio=med["B"] / med["A"], cpu_ratio=mcpu["B"] / mcpu["A"],
                         cpu_saved_s=mcpu["A"] - mcpu["B"], same=same)
            line += (f"  {med['B'] / med['A']:8.2f}  {mcpu['B'] / mcpu['A']:7.2f}"
                     f"  {mcpu['A'] - mcpu['B']:9.3f}  {'yes' if same else 'NO'}")
        doc["commands"][cmd] = entry  # type: ignore[index]
        print(line)
    flow = [c for c in ("ingest", "replay", "report") if c in commands]
    if ns.pandas and flow:
        pd_s = statistics.median(parse)
        doc["pandas_read_csv_s"] = parse
        doc["end_to_end"] = {}
        for v in variants:
            # per round: the sum of the three commands, then the median over rounds
            sums = [sum(times[c][v][i] for c in flow) for i in range(ns.reps)]
            e2e = statistics.median(sums)
            doc["end_to_end"][v] = {"sums_s": sums, "median_s": e2e,  # type: ignore[index]
                                    "ratio_to_pandas": e2e / pd_s}
            print(f"{v}: {' + '.join(flow)} = {e2e:.2f} s wall = {e2e / pd_s:.2f}x "
                  f"pandas.read_csv ({pd_s:.2f} s, median of {len(parse)})")
    if ns.out:
        Path(ns.out).write_text(json.dumps(doc, indent=1), encoding="utf-8")
    if not ns.data:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
