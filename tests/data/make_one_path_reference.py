"""Reference values of every bundled robot taken before the one-path change (issue 11)."""
import json
from pathlib import Path

import numpy as np

import vdcgraph
from vdcgraph.analysis.stability import stability

out = {}
for p in sorted(Path("robots").glob("*.yaml")):
    m = vdcgraph.load_robot(p)
    rep = stability(m)
    r = vdcgraph.simulate(m, duration=3.0)
    k = np.arange(0, r.t.size, 50)
    series = {name: r.series[name][k].tolist() for name in r.plant.input_names + ("tip_error",) if name in r.series}
    out[m.name] = {"spectral_radius": rep.spectral_radius, "steps": k.tolist(), "series": series}
    print(m.name, rep.spectral_radius)
Path("tests/data/one_path_reference.json").write_text(json.dumps(out, indent=1))
