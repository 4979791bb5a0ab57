"""Run every benchmark under benchmarks/ (bench_*.py) in turn and print their tables."""

import runpy
import sys
from pathlib import Path

here = Path(__file__).parent
for path in sorted(here.glob("bench_*.py")):
    if len(sys.argv) > 1 and not any(a in path.stem for a in sys.argv[1:]):
        continue
    print(f"\n## {path.stem}\n", flush=True)
    runpy.run_path(str(path), run_name="__main__")
