"""CasADi functions compiled to C by the system compiler, with compiled objects cached.

CasADi's JIT (about 5x faster per point than its virtual machine) compiles generated C at
construction; each sweep worker is a process of its own and builds the same NLP, so the
compiled objects are kept by content (:mod:`design.tuning.ccache`): the same generated source is
compiled once per machine and user, not once per process. Without a working C compiler the
functions run on CasADi's virtual machine, with a warning.
"""

from __future__ import annotations

import contextlib
import os
import shlex
import shutil
import sys
import tempfile
import threading
import warnings

from . import ccache

__all__ = ["compiled"]

FLAGS = ["-O2"]
_LOCK = threading.Lock()  # compiling changes the process's working directory


def _options(name: str, folder: str) -> dict:
    cc = shlex.split(os.environ.get("CC", "cc"))
    wrapper = [sys.executable, "-S", ccache.__file__, *cc, "--"]
    return {"jit": True, "compiler": "shell", "jit_name": name, "jit_temp_suffix": False, "jit_cleanup": False,
            "jit_options": {"flags": FLAGS, "verbose": False, "directory": folder + os.sep, "cleanup": False,
                            "compiler": " ".join(shlex.quote(a) for a in wrapper),
                            "linker": " ".join(shlex.quote(a) for a in cc)}}


def compiled(build, jit: bool, name: str):
    """``build(options)`` with CasADi JIT options when ``jit``, else ``build({})``.

    Each build gets a private folder (deterministic file names in it, so that the
    generated source, and so its cache key, is the same in every process); the folder is
    removed once the library is loaded."""
    if jit:
        with _LOCK:
            folder = None
            try:
                folder = tempfile.mkdtemp(prefix=f"{name}-", dir=ccache.private_dir())
                # some generated sources follow the working directory: compile inside the folder
                with contextlib.chdir(folder):
                    return build(_options(name, folder))
            except (RuntimeError, OSError) as exc:
                warnings.warn(f"CasADi JIT compilation failed, solving without it: {exc}", RuntimeWarning)
            finally:
                if folder is not None:
                    shutil.rmtree(folder, ignore_errors=True)
    return build({})
