"""Profile one ``fswlog`` command in-process: cProfile for time, an RSS sampler for memory.

    python benchmarks/profile_cli.py OUT.json -- ingest big.csv -o big.mcap --force

Runs the installed CLI entry point (``fswlog.cli.main``) exactly as the ``fswlog``
script does, but inside this process, with

- :mod:`cProfile` on the main thread (function times; C functions such as zstd's
  ``compress``, ``zlib.crc32`` and pyarrow's ``read_csv`` appear as their own entries,
  with their callers, so read- and write-side CRC/compression can be told apart);
- a sampler thread that reads ``/proc/self/statm`` every few ms and records the main
  thread's Python stack at each sample (a py-spy-free sampling profile), so the peak
  resident set can be attributed to the fswlog function that was running when it was
  reached; ``ru_maxrss`` gives the exact peak. Other threads (fswlog's compression and
  decompression workers, which cProfile does not see) are sampled too: the innermost
  fswlog frame of each busy worker is counted.

Writes a JSON document (see :func:`main`) for ``benchmarks/run.py``. Used by the harness
only; the timings are inflated by the profiler (reported as such).
"""

from __future__ import annotations

import collections
import cProfile
import json
import os
import pstats
import resource
import sys
import threading
import time

PAGE = os.sysconf("SC_PAGE_SIZE")
INTERVAL_S = 0.004


def _rss_bytes() -> int:
    with open("/proc/self/statm", "rb") as f:
        return int(f.read().split()[1]) * PAGE


def _frame_name(code) -> str:
    fn = code.co_filename.replace("\\", "/")
    for root in ("/fswlog/", "/cli/"):
        i = fn.rfind(root)
        if i >= 0:
            return f"{fn[i + 1:]}:{code.co_name}"
    return f"{os.path.basename(fn)}:{code.co_name}"


def _own(name: str) -> bool:
    return name.startswith("fswlog/") or name.startswith("cli/")


class Sampler(threading.Thread):
    def __init__(self, main_ident: int) -> None:
        super().__init__(daemon=True)
        self.main_ident = main_ident
        self.stop = threading.Event()
        self.samples: list[tuple[float, int]] = []
        self.peak_rss = 0
        self.peak_stack: list[str] = []
        self.peak_t = 0.0
        self.leaf_fswlog: collections.Counter[str] = collections.Counter()
        self.leaf_any: collections.Counter[str] = collections.Counter()
        # other threads (e.g. compression / decompression workers): innermost fswlog frame
        self.workers: collections.Counter[str] = collections.Counter()
        self.t0 = time.perf_counter()

    def run(self) -> None:
        while not self.stop.is_set():
            rss = _rss_bytes()
            t = time.perf_counter() - self.t0
            frames = sys._current_frames()
            for ident, wf in frames.items():
                if ident in (self.main_ident, threading.get_ident()):
                    continue
                while wf is not None:
                    name = _frame_name(wf.f_code)
                    if _own(name):
                        self.workers[name] += 1
                        break
                    wf = wf.f_back
            frame = frames.get(self.main_ident)
            stack = []
            while frame is not None:
                stack.append(_frame_name(frame.f_code))
                frame = frame.f_back
            if stack:
                self.leaf_any[stack[0]] += 1
                own = next((s for s in stack if _own(s)), None)
                if own:
                    self.leaf_fswlog[own] += 1
            self.samples.append((round(t, 4), rss))
            if rss > self.peak_rss:
                self.peak_rss, self.peak_t = rss, t
                self.peak_stack = [s for s in stack if _own(s)][:12]
            self.stop.wait(INTERVAL_S)


def _label(func: tuple[str, int, str]) -> str:
    filename, line, name = func
    if filename == "~":
        return name
    fn = filename.replace("\\", "/")
    for root in ("/fswlog/", "/cli/"):
        i = fn.rfind(root)
        if i >= 0:
            return f"{fn[i + 1:]}:{line}({name})"
    return f"{os.path.basename(fn)}:{line}({name})"


def _stats_doc(prof: cProfile.Profile, top: int = 40) -> dict:
    st = pstats.Stats(prof)
    rows = []
    for func, (_cc, nc, tt, ct, callers) in st.stats.items():  # type: ignore[attr-defined]
        rows.append({
            "func": _label(func), "ncalls": nc, "tottime": tt, "cumtime": ct,
            "callers": {_label(c): {"ncalls": v[1], "tottime": v[2], "cumtime": v[3]}
                        for c, v in callers.items()},
        })
    by_tot = sorted(rows, key=lambda r: -r["tottime"])[:top]
    by_cum = sorted((r for r in rows if r["func"].startswith(("fswlog/", "cli/"))),
                    key=lambda r: -r["cumtime"])[:top]
    keep = {r["func"] for r in by_tot} | {r["func"] for r in by_cum}
    return {
        "total_tt": sum(r["tottime"] for r in rows),
        "by_tottime": [r["func"] for r in by_tot],
        "by_cumtime_fswlog": [r["func"] for r in by_cum],
        "functions": {r["func"]: r for r in rows if r["func"] in keep or _interesting(r)},
    }


_INTERESTING = ("compress", "decompress", "crc32", "read_csv", "tobytes", "sha256",
                "update", "write", "read", "concatenate", "replay", "frombuffer")


def _interesting(r: dict) -> bool:
    f = r["func"]
    return r["cumtime"] > 0.005 and any(k in f for k in _INTERESTING)


def main() -> int:
    out_path = sys.argv[1]
    args = sys.argv[sys.argv.index("--") + 1:]
    sampler = Sampler(threading.get_ident())
    sampler.start()
    prof = cProfile.Profile()
    code = 0
    t0 = time.perf_counter()
    prof.enable()
    try:
        from fswlog.cli import main as cli_main

        cli_main(args=args, prog_name="fswlog", standalone_mode=False)
    except SystemExit as e:  # handle_errors exits on an fswlog error
        code = e.code if isinstance(e.code, int) else 1
    finally:
        prof.disable()
        wall = time.perf_counter() - t0
        sampler.stop.set()
        sampler.join()
    doc = {
        "args": args,
        "exit_code": code,
        "wall_s_under_profile": wall,
        "ru_maxrss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
        # largest single worker process, if the command used any (not profiled)
        "children_maxrss_bytes": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024,
        "sampled_peak_rss_bytes": sampler.peak_rss,
        "sampled_peak_t_s": sampler.peak_t,
        "peak_stack": sampler.peak_stack,
        "sample_interval_s": INTERVAL_S,
        "n_samples": len(sampler.samples),
        "rss_timeline": sampler.samples[:: max(1, len(sampler.samples) // 400)],
        "samples_by_fswlog_function": sampler.leaf_fswlog.most_common(25),
        "samples_by_leaf_function": sampler.leaf_any.most_common(25),
        "worker_thread_samples_by_fswlog_function": sampler.workers.most_common(15),
        "cprofile": _stats_doc(prof),
    }
    with open(out_path, "w", encoding="utf-8") as f:
        json.dump(doc, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
