# Wall time of `sortcell estimate` against the two numpy/scipy scripts on one directory of
# recordings, run in turns so that all three meet the same machine (this VM's speed drifts
# by tens of percent within minutes). Prints each command's median, min and max and the
# ratios of the medians.
# Usage: python3 bench/estimate_vs_scipy.py DIR [ROUNDS]   (after `cargo build --release`)
#   each round: sortcell 5 times, scipy_reference.py once, scipy_equivalent.py once.
import glob, os, statistics, subprocess, sys, time

here = os.path.dirname(os.path.abspath(__file__))
d, rounds = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 5
files = sorted(glob.glob(os.path.join(d, "*.csv")))
sortcell = os.path.join(here, "..", "target", "release", "sortcell")
commands = {
    "sortcell": ([sortcell, "estimate", "--thickness-mm", "48"] + files, 5),
    "scipy_reference.py": (["python3", os.path.join(here, "scipy_reference.py"), d], 1),
    "scipy_equivalent.py": (["python3", os.path.join(here, "scipy_equivalent.py"), d], 1),
}
times = {name: [] for name in commands}
for _ in range(rounds):
    for name, (cmd, repeats) in commands.items():
        for _ in range(repeats):
            start = time.perf_counter()
            subprocess.run(cmd, stdout=subprocess.DEVNULL, check=False)
            times[name].append(time.perf_counter() - start)
print(f"{len(files)} files in {d}, {rounds} rounds")
for name, t in times.items():
    print(f"{name:20s} median {statistics.median(t):.3f} s  min {min(t):.3f}  max {max(t):.3f}")
ours = statistics.median(times["sortcell"])
for name in list(commands)[1:]:
    print(f"ratio {name:20s} {statistics.median(times[name]) / ours:.1f}x")
