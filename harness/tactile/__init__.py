"""The common tactile sensor model (docs/design.md, "The tactile model").

`kernels`, the compiled loops, is loaded on first use: importing numba costs ~0.4 s, and
every command imports this package (for the descriptors' names) whether it reads a pad
or not.
"""

import importlib.util
import sys


def _on_first_use(name: str):
    spec = importlib.util.find_spec(name)
    spec.loader = importlib.util.LazyLoader(spec.loader)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


kernels = _on_first_use(f"{__name__}.kernels")
