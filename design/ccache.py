"""A compiler cache for CasADi's JIT: ``python ccache.py CC ARGS...`` runs ``CC ARGS...``
unless an object compiled from the same source with the same arguments and compiler is
cached, in which case it copies that object instead.

CasADi's shell compiler calls ``CC -O2 -fPIC -c SOURCE -o OBJECT``; the key is the source
text, every argument but the file names, and the compiler's path, size and mtime. Standard
library only (it runs as a separate process at every JIT compilation).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile

__all__ = ["cache_dir", "main"]


def cache_dir() -> str:
    return os.environ.get("DESIGN_JIT_CACHE") or os.path.join(tempfile.gettempdir(), "design-jit", "objects")


def _key(argv: list[str]) -> tuple[str, str, str] | None:
    """(cache key, source path, output path), or None if the call is not one compilation."""
    try:
        out = argv[argv.index("-o") + 1]
    except (ValueError, IndexError):
        return None
    sources = [a for a in argv if a.endswith(".c")]
    if len(sources) != 1 or "-c" not in argv:
        return None
    h = hashlib.sha256()
    compiler = shutil.which(argv[0]) or argv[0]
    try:
        st = os.stat(compiler)
        h.update(f"{compiler}\0{st.st_size}\0{st.st_mtime_ns}\0".encode())
    except OSError:
        return None
    for a in argv:
        if a not in (out, sources[0]):
            h.update(a.encode() + b"\0")
    with open(sources[0], "rb") as f:
        h.update(f.read())
    return h.hexdigest(), sources[0], out


def main(argv: list[str]) -> int:
    key = _key(argv)
    if key is None:
        return subprocess.call(argv)
    digest, _, out = key
    cached = os.path.join(cache_dir(), digest[:2], digest + ".o")
    if os.path.exists(cached):
        shutil.copyfile(cached, out)
        return 0
    code = subprocess.call(argv)
    if code == 0:
        os.makedirs(os.path.dirname(cached), exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(cached), suffix=".tmp")
        os.close(fd)
        shutil.copyfile(out, tmp)
        os.replace(tmp, cached)  # atomic: a concurrent reader sees the whole object or none
    return code


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
