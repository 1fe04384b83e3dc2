"""Where a compiled kernel spends its time on numba's reference counts (needs gdb).

    python bench/refcount_sites.py [--method implicit-verlet] [--fed-length-lc 20]
                                   [--hits 3000] [--json FILE] [--set KEY=VALUE ...]

numba increments and decrements the reference count of every array an inlined helper takes
as an argument, and its pruning pass does not remove the pair across the helper's branches:
called once a particle, each array costs two atomic operations (~20 ns) per particle-step.
That made `implicit-verlet` 2.2 times slower with the same results (docs/performance.md).
This script finds such sites: it runs examples/steady.toml with the method in a child
process (compiled first, in a fresh numba cache), attaches gdb, breaks on the kernel's
``NRT_incref`` for ``--hits`` calls, reads each call's return address and names the
compiled function and 64-byte block it returns into. Ten hits at consecutive addresses of
one block, as often as a per-particle loop runs, is a State (nine arrays) plus the scratch
passed to a helper in that loop. Counts are proportional to how often a site runs, not to
its cost. Prints the sites, most frequent first (or writes them as JSON).
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: the child: compile on a tiny run, write the kernels' symbol map, say ready, run the case
CHILD = r"""
import os, re, sys, time
from sheetfold import cli
from sheetfold.integrators import implicit, semi_implicit
method, fed, out, ready = sys.argv[1:5]
args = ["run", "examples/steady.toml", "--out", out, "--force", "--quiet",
        "--set", f'numerics.method="{method}"', "--set", 'run.until="length"']
for extra in sys.argv[5:]:
    args += ["--set", extra]
cli.main(args + ["--set", "run.fed_length_lc=0.2"])
entries = []
for kernel in (implicit.advance, semi_implicit.advance):
    for overload in kernel.overloads.values():
        lib = overload.library
        for name in re.findall(r'define[^@]*@"?([^"(\s]+)"?\(', lib.get_llvm_str()):
            try:
                entries.append((lib.get_pointer_to_function(name), name))
            except Exception:
                pass
entries.sort()
with open(ready + ".map", "w") as f:
    ends = [a for a, _ in entries[1:]] + [entries[-1][0] + (1 << 20)]
    for (address, name), after in zip(entries, ends):
        f.write(f"{address:x} {after - address:x} {re.sub(r'B[0-9]+v[0-9]+B.*', '', name)}\n")
open(ready, "w").write(str(os.getpid()))
time.sleep(2.0)
cli.main(args + ["--set", f"run.fed_length_lc={fed}"])
"""


def symbols(path: Path) -> list[tuple[int, int, str]]:
    rows = []
    for line in path.read_text().splitlines():
        address, size, name = line.split(None, 2)
        rows.append((int(address, 16), int(size, 16), name))
    return rows


def sites(returns: list[int], table: list[tuple[int, int, str]]) -> collections.Counter:
    """Count return addresses by (function, 64-byte block)."""
    counts: collections.Counter = collections.Counter()
    for r in returns:
        row = next((t for t in table if t[0] <= r < t[0] + t[1]), None)
        counts[(row[2], (r - row[0]) // 64 * 64) if row else ("?", r)] += 1
    return counts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--method", default="implicit-verlet")
    ap.add_argument("--fed-length-lc", type=float, default=20.0)
    ap.add_argument("--hits", type=int, default=3000)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="another setting of the run (e.g. sheet.self_contact=true)")
    args = ap.parse_args(argv)
    if shutil.which("gdb") is None:
        raise SystemExit("bench/refcount_sites.py needs gdb on the PATH (it breaks on the "
                         "kernel's NRT_incref); install it, or profile with perf instead")
    with tempfile.TemporaryDirectory(prefix="sheetfold-refcount-") as tmpname:
        tmp = Path(tmpname)
        ready = tmp / "ready"
        env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp / "numba")}
        child = subprocess.Popen([sys.executable, "-c", CHILD, args.method,
                                  str(args.fed_length_lc), str(tmp / "run"), str(ready),
                                  *args.set],
                                 cwd=ROOT, env=env, stdout=subprocess.DEVNULL)
        while not ready.exists():
            if child.poll() is not None:
                raise SystemExit(f"the run failed (exit {child.returncode})")
            time.sleep(0.2)
        table = symbols(Path(str(ready) + ".map"))
        incref = next(a for a, _, name in table if name == "NRT_incref")
        script = tmp / "cmds.gdb"
        script.write_text(f"set pagination off\nbreak *{incref:#x}\ncommands\nsilent\n"
                          'printf "RET %lx\\n", *(long*)$rsp\ncontinue\nend\ncontinue\n')
        gdb = subprocess.Popen(["gdb", "-p", ready.read_text(), "-batch", "-x", str(script)],
                               stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        returns = []
        for line in gdb.stdout:
            if line.startswith("RET "):
                returns.append(int(line.split()[1], 16))
                if len(returns) >= args.hits:
                    break
        child.kill()
        gdb.kill()
    counts = sites(returns, table)
    rows = [{"function": re.sub(r"^_ZN\d+", "", f), "block": b, "hits": n}
            for (f, b), n in counts.most_common()]
    if args.json:
        args.json.write_text(json.dumps({"benchmark": "refcount_sites", "method": args.method,
                                         "hits": len(returns), "sites": rows}, indent=1))
    for row in rows[:25]:
        print(f"{row['hits']:6d}  {row['function']}+{row['block']:#x}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
