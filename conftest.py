"""Repository-level pytest settings.

The packages are imported here, before collection, so that the doctest
collector (``--import-mode=importlib``) finds the canonical modules in
``sys.modules`` instead of importing a second copy of a module (two copies
of ``marsmarket.errors`` would mean two ``InputError`` classes).
"""

import importlib
import pkgutil

import marsmarket
import solvers
import verify

collect_ignore_glob = ["notebooks/*.py", "benchmarks/*.py", "build/*"]

for _pkg in (marsmarket, solvers, verify):
    for _info in pkgutil.walk_packages(_pkg.__path__, _pkg.__name__ + "."):
        importlib.import_module(_info.name)
