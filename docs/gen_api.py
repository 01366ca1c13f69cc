"""Write docs/api.md from the docstrings: `python docs/gen_api.py`."""

import importlib
import inspect
from pathlib import Path

MODULES = [
    "awevsm", "awevsm.vsm.geometry", "awevsm.io.kitefile", "awevsm.vsm.polars", "awevsm.vsm.vortex", "awevsm.vsm.circulation", "awevsm.vsm.wake",
    "awevsm.vsm.solve", "awevsm.vsm.loads", "awevsm.vsm.parasitic", "awevsm.vsm.state", "awevsm.analyses.derivatives", "awevsm.analyses.downwash", "awevsm.analyses.continuation",
    "awevsm.analyses.sweep", "awevsm.analyses.frozen", "awevsm.analyses.lut", "awevsm.flight.tether", "awevsm.flight.problem", "awevsm.flight.balance", "awevsm.flight.guess", "awevsm.flight.parameters", "awevsm.flight.levenberg_marquardt", "awevsm.flight.evaluation", "awevsm.flight.solve", "awevsm.flight.sensitivity", "awevsm.flight.dynamics", "awevsm.plots", "awevsm.validation.cases", "awevsm.validation.report", "awevsm.validation.megawes_table",
    "awevsm.compilation_cache", "awevsm.checks", "awevsm.memory", "awevsm.io.outputs", "awevsm.io.avl_import",
]  # fmt: skip


def main():
    out = ["# API reference", "", "Generated from the docstrings by `python docs/gen_api.py`.", ""]
    for name in MODULES:
        try:
            mod = importlib.import_module(name)
        except ImportError:
            continue
        out += [f"## `{name}`", "", inspect.getdoc(mod) or "", ""]
        names = getattr(mod, "__all__", [])
        for n in names:
            obj = getattr(mod, n, None)
            if obj is None or (name != "awevsm" and getattr(obj, "__module__", name) != name):
                continue
            if name == "awevsm":
                continue
            try:
                sig = str(inspect.signature(obj)) if callable(obj) else ""
            except (TypeError, ValueError):
                sig = ""
            kind = "class" if inspect.isclass(obj) else "function" if callable(obj) else "data"
            out += [f"### `{n}{sig}` ({kind})", "", inspect.getdoc(obj) or "", ""]
    Path(__file__).with_name("api.md").write_text("\n".join(out))


if __name__ == "__main__":
    main()
