#!/usr/bin/env python
"""Per-stage parallel benchmark of ``fswlog campaign``: ``--jobs 1`` against ``--jobs 2``
(and a two-worker Dask cluster), the same run, paired.

    .venv/bin/python benchmarks/parallel.py                 # 3 pairs, writes BENCHMARKS.md
    .venv/bin/python benchmarks/parallel.py --pairs 5 --no-cluster

Each configuration is the installed ``fswlog campaign FOLDER -o OUT --force`` command in
a fresh process; the configurations run interleaved (A, B, A, B, ...: a shared machine's
load hits both alike) and the medians are reported. The stages are timed from the
command's own progress lines on stderr (read as they come): ingest + replay (up to
``report rmspe …``), report (up to ``Rerun recording …``), the view (up to the end).
Also measured: the start-up of a two-process pool, a worker's numba load (the compiled
kernel from its cache, in a fresh process), the machine's load (load average and the CPU
other processes used during the runs), and that every configuration wrote the same bytes
(every output except the ``.rrd``, whose chunk ids are random by design).

The results go to ``benchmarks/parallel.json`` and to the section between
``<!-- parallel:begin -->`` and ``<!-- parallel:end -->`` of BENCHMARKS.md (kept by
``benchmarks/run.py``).
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))

from run import ForeignLoad, loadavg, machine  # noqa: E402

FSWLOG = Path(sys.executable).parent / "fswlog"
BEGIN, END = "<!-- parallel:begin -->", "<!-- parallel:end -->"
MARKS = {"report rmspe": "report", "Rerun recording": "view"}


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_campaign(folder: Path, out: Path, args: list[str]) -> dict[str, Any]:
    """One ``fswlog campaign`` process: wall time, CPU of it and its children, stage
    times from the progress lines."""
    cmd = [str(FSWLOG), "campaign", str(folder), "-o", str(out), "--force", *args]
    stamps: list[tuple[float, str]] = []
    c0 = _children_cpu()
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    assert proc.stderr is not None

    def read() -> None:
        assert proc.stderr is not None
        for line in proc.stderr:
            stamps.append((time.perf_counter() - t0, line.rstrip("\n")))

    reader = threading.Thread(target=read)
    reader.start()
    rc = proc.wait()
    reader.join()
    wall = time.perf_counter() - t0
    if rc != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {rc}: "
                           + "\n".join(s for _t, s in stamps[-5:]))
    bounds = {"ingest_replay": 0.0}
    order = ["ingest_replay"]
    for t, line in stamps:
        for text, stage in MARKS.items():
            if line.startswith(text) and stage not in bounds:
                bounds[stage] = t
                order.append(stage)
    stages = {}
    for i, stage in enumerate(order):
        end = bounds[order[i + 1]] if i + 1 < len(order) else wall
        stages[stage] = end - bounds[stage]
    return {"wall_s": wall, "cpu_s": _children_cpu() - c0, "stages_s": stages}


def digests(out: Path) -> dict[str, str]:
    """sha256 of every output except the recording (its own path replaced)."""
    return {p.name: hashlib.sha256(p.read_bytes().replace(str(out).encode() + b"/",
                                                          b"OUT/")).hexdigest()
            for p in sorted(out.iterdir()) if p.suffix != ".rrd" and p.is_file()}


def pool_startup_s(reps: int = 5) -> float:
    """Median seconds to start a two-process pool and run one trivial item on each."""
    code = ("import time; from fswlog.parallel import LocalWorkers, map_files\n"
            "ts = []\n"
            f"for _ in range({reps}):\n"
            "    t = time.perf_counter()\n"
            "    with LocalWorkers(2) as w: map_files(abs, [1, 2], w)\n"
            "    ts.append(time.perf_counter() - t)\n"
            "import statistics; print(statistics.median(ts))")
    return float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                check=True).stdout)


def numba_load_s() -> dict[str, float]:
    """A fresh process: importing fswlog.campaign, then loading the compiled kernel."""
    code = ("import time; t = time.perf_counter(); from fswlog import campaign\n"
            "a = time.perf_counter() - t; t = time.perf_counter(); campaign.warm_up()\n"
            "print(a, time.perf_counter() - t)")
    a, b = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True).stdout.split()
    return {"import_s": float(a), "kernel_load_s": float(b)}


def _median(runs: list[dict[str, Any]], key: str) -> float:
    return statistics.median(r[key] for r in runs)


def _stage_medians(runs: list[dict[str, Any]]) -> dict[str, float]:
    names = sorted({s for r in runs for s in r["stages_s"]})
    return {s: statistics.median(r["stages_s"].get(s, 0.0) for r in runs) for s in names}


def measure(folder: Path, pairs: int, cluster: bool) -> dict[str, Any]:
    configs: dict[str, list[str]] = {"jobs1": ["-j", "1"], "jobs2": ["-j", "2"]}
    runs: dict[str, list[dict[str, Any]]] = {k: [] for k in configs}
    sums: dict[str, dict[str, str]] = {}
    doc: dict[str, Any] = {"folder": str(folder), "pairs": pairs,
                           "welds": sum(1 for p in folder.iterdir() if p.name.endswith(
                               (".csv", ".csv.gz", ".parquet", ".mat", ".mf4", ".mcap")))}
    with tempfile.TemporaryDirectory() as tmp, ForeignLoad() as load:
        doc["loadavg_start"] = loadavg()
        for i in range(pairs):
            order = list(configs) if i % 2 == 0 else list(configs)[::-1]
            for name in order:
                out = Path(tmp) / name
                r = run_campaign(folder, out, configs[name])
                runs[name].append(r)
                sums[name] = digests(out)
                print(f"pair {i + 1}/{pairs} {name}: {r['wall_s']:.2f} s "
                      f"{ {k: round(v, 2) for k, v in r['stages_s'].items()} }",
                      file=sys.stderr, flush=True)
        doc["loadavg_end"] = loadavg()
    doc["foreign_cpu_cores"] = load.cores
    doc["runs"] = runs
    doc["same_bytes"] = len({json.dumps(s, sort_keys=True) for s in sums.values()}) == 1
    doc["medians"] = {k: {"wall_s": _median(v, "wall_s"), "cpu_s": _median(v, "cpu_s"),
                          "stages_s": _stage_medians(v)} for k, v in runs.items()}
    pair_ratios = [a["wall_s"] / b["wall_s"] for a, b in zip(runs["jobs1"], runs["jobs2"],
                                                            strict=True)]
    doc["speedup_pairs"] = pair_ratios
    doc["speedup_median"] = statistics.median(pair_ratios)
    try:
        doc["autogroup"] = Path("/proc/sys/kernel/sched_autogroup_enabled").read_text().strip() == "1"
    except OSError:
        doc["autogroup"] = None
    doc["pool_startup_s"] = pool_startup_s()
    doc["numba_load"] = numba_load_s()
    if cluster:
        doc["cluster"] = measure_cluster(folder, pairs)
    return doc


def measure_cluster(folder: Path, pairs: int) -> dict[str, Any]:
    """``--no-view`` campaigns: serial against a two-worker LocalCluster (one thread
    per worker process), paired; the rmspe.json bytes compared."""
    from distributed import LocalCluster

    out: dict[str, Any] = {"serial": [], "cluster": []}
    with LocalCluster(processes=True, n_workers=2, threads_per_worker=1,
                      dashboard_address=":0", host="127.0.0.1") as c, \
            tempfile.TemporaryDirectory() as tmp:
        configs = {"serial": ["--no-view", "-j", "1"],
                   "cluster": ["--no-view", "--scheduler", c.scheduler_address]}
        json_bytes = {}
        for i in range(pairs):
            order = list(configs) if i % 2 == 0 else list(configs)[::-1]
            for name in order:
                d = Path(tmp) / name
                out[name].append(run_campaign(folder, d, configs[name]))
                json_bytes[name] = (d / "rmspe.json").read_bytes().replace(
                    str(d).encode() + b"/", b"OUT/")
                print(f"cluster pair {i + 1}/{pairs} {name}: "
                      f"{out[name][-1]['wall_s']:.2f} s", file=sys.stderr, flush=True)
        out["rmspe_json_identical"] = json_bytes["serial"] == json_bytes["cluster"]
    out["median_s"] = {k: _median(out[k], "wall_s") for k in configs}
    out["speedup_median"] = statistics.median(
        a["wall_s"] / b["wall_s"] for a, b in zip(out["serial"], out["cluster"], strict=True))
    return out


def markdown(doc: dict[str, Any], meta: dict[str, Any], command: str) -> str:
    m1, m2 = doc["medians"]["jobs1"], doc["medians"]["jobs2"]
    n = doc["welds"]
    L = [BEGIN, "## Parallel campaign: `--jobs 1` against `--jobs 2`, and a Dask cluster", "",
         f"- Date: {meta['date']}; command: `{command}`",
         f"- Machine: {meta['machine']['cpu']}, {meta['machine']['logical_cpus']} logical "
         f"cores; Python {meta['machine']['python']}; commit "
         f"{meta['machine']['git'].get('commit', '?')[:12]}",
         f"- Load: load average {doc['loadavg_start']} at the start, {doc['loadavg_end']} "
         f"at the end; other processes used {doc['foreign_cpu_cores']:.2f} of the "
         f"{meta['machine']['logical_cpus']} cores during the runs (their work slows "
         "both configurations; the pairs are interleaved so it hits both alike)",
         f"- `fswlog campaign {doc['folder']} -o OUT --force` ({n} welds), {doc['pairs']} "
         "pairs, medians; every configuration wrote the same bytes: "
         f"{'yes' if doc['same_bytes'] else '**NO**'}", ""]
    L += ["| stage | `--jobs 1` | `--jobs 2` | speed-up |", "|---|---|---|---|"]
    for s in ("ingest_replay", "report", "view"):
        a, b = m1["stages_s"].get(s), m2["stages_s"].get(s)
        if a is None or b is None:
            continue
        L.append(f"| {s.replace('_', ' + ')} | {a:.2f} s | {b:.2f} s | {a / b:.2f}× |")
    L.append(f"| **whole command** (wall) | {m1['wall_s']:.2f} s | {m2['wall_s']:.2f} s | "
             f"**{doc['speedup_median']:.2f}×** (median of the pairs' ratios; target ≥ 1.5×) |")
    L.append(f"| CPU of the command (user + sys) | {m1['cpu_s']:.2f} s | {m2['cpu_s']:.2f} s "
             f"| {m2['cpu_s'] / m1['cpu_s']:.2f}× the work |")
    L.append(f"| cores the command got (CPU / wall) | {m1['cpu_s'] / m1['wall_s']:.2f} | "
             f"{m2['cpu_s'] / m2['wall_s']:.2f} | |")
    L += ["", "Pair ratios (jobs 1 / jobs 2): "
          + ", ".join(f"{r:.2f}" for r in doc["speedup_pairs"]) + ".",
          f"Pool start-up (two processes, forked, one trivial item each): "
          f"{doc['pool_startup_s'] * 1e3:.0f} ms. A fresh process imports fswlog.campaign in "
          f"{doc['numba_load']['import_s']:.2f} s and loads the compiled kernel in "
          f"{doc['numba_load']['kernel_load_s']:.2f} s; the pool's workers are forked "
          "after the parent has loaded it, so they pay neither.", ""]
    if doc.get("autogroup"):
        L += ["The kernel schedules by autogroup (`/proc/sys/kernel/sched_autogroup_enabled` "
              "= 1): every session gets an equal share of the CPUs, however many processes "
              "it runs. When other sessions keep the cores busy, `--jobs 2` cannot get "
              "more CPU than `--jobs 1` (the \"cores the command got\" row), so the "
              "speed-up measured then is bounded by that share, not by fswlog.", ""]
    c = doc.get("cluster")
    if c:
        per_weld = statistics.median(r["cpu_s"] for r in c["serial"])
        L += ["### Dask cluster", "",
              "`fswlog campaign FOLDER -o OUT --no-view --scheduler ADDRESS` on a "
              "`LocalCluster(processes=True, n_workers=2, threads_per_worker=1)` of this "
              f"machine against `-j 1 --no-view`, {doc['pairs']} pairs:", "",
              "| configuration | median wall |", "|---|---|",
              f"| serial (`-j 1`) | {c['median_s']['serial']:.2f} s |",
              f"| two Dask workers | {c['median_s']['cluster']:.2f} s "
              f"({c['speedup_median']:.2f}×) |", "",
              "rmspe.json of the cluster run equals the serial run's byte for byte: "
              f"{'yes' if c['rmspe_json_identical'] else '**NO**'}.",
              f"One worker core ingests, replays and reports "
              f"{60 * n / per_weld:.0f} welds per minute of the sample campaign's size "
              f"({per_weld / n:.2f} s of CPU per weld: the median CPU time of the serial "
              "`--no-view` runs, start-up included, over the welds).", ""]
    L.append(END)
    return "\n".join(L)


def write_section(path: Path, section: str) -> None:
    text = path.read_text() if path.exists() else "# Benchmarks\n"
    if BEGIN in text and END in text:
        text = text[:text.index(BEGIN)] + section + text[text.index(END) + len(END):]
    else:
        text = text.rstrip("\n") + "\n\n" + section + "\n"
    path.write_text(text)


def main() -> None:
    # the commands run as a user's install runs them: with their bytecode cached (an
    # environment that sets PYTHONDONTWRITEBYTECODE recompiles fswlog's modules in every
    # process, 0.5-0.8 s here, which no user pays)
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--folder", type=Path, default=REPO / "sample_logs")
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--no-cluster", action="store_true", help="Skip the Dask cluster runs.")
    ap.add_argument("--out", type=Path, default=REPO / "BENCHMARKS.md")
    ap.add_argument("--json", type=Path, default=HERE / "parallel.json")
    args = ap.parse_args()
    meta = {"date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
            "machine": machine()}
    doc = measure(args.folder.resolve(), args.pairs, cluster=not args.no_cluster)
    try:
        folder = args.folder.resolve().relative_to(REPO)
    except ValueError:
        folder = args.folder
    doc["folder"] = str(folder)
    command = "python benchmarks/parallel.py " + " ".join(sys.argv[1:])
    args.json.write_text(json.dumps({"meta": meta, "results": doc}, indent=1))
    write_section(args.out, markdown(doc, meta, command.strip()))
    print(f"wrote {args.out} and {args.json}", file=sys.stderr)


if __name__ == "__main__":
    os.environ.setdefault("PYTHONWARNINGS", "ignore")
    main()
