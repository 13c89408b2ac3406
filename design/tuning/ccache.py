"""A compiler cache for CasADi's JIT: ``python ccache.py CC [CC flags] -- ARGS...`` runs
``CC [CC flags] ARGS...`` unless an object compiled from the same source with the same
arguments by the same compiler is cached, in which case it copies that object instead.

CasADi's shell compiler calls ``CC -O2 -fPIC -c SOURCE -o OBJECT``. The key is the source
text, every argument but the file names, the compiler's reported version and target
(``-dumpfullversion -dumpmachine``) with the path, size and mtime of its driver, and the
machine. The cache is this user's alone (a folder of mode 0700 that this user owns); a cache
that cannot be written is only a slower compile. Standard library only: it runs as a
separate process at every JIT compilation.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile

__all__ = ["cache_dir", "main"]


def private_dir(*parts: str) -> str:
    """A folder under the temporary directory that only this user can read and write."""
    path = os.path.join(tempfile.gettempdir(), f"design-jit-{os.getuid() if hasattr(os, 'getuid') else 'user'}",
                        *parts)
    os.makedirs(path, mode=0o700, exist_ok=True)
    top = os.path.dirname(path) if parts else path
    st = os.stat(top)
    if hasattr(os, "getuid") and (st.st_uid != os.getuid() or st.st_mode & 0o077):
        raise PermissionError(f"{top} is not this user's private folder")
    return path


def cache_dir() -> str:
    return os.environ.get("DESIGN_JIT_CACHE") or private_dir("objects")


def _compiler_identity(cc: list[str]) -> bytes:
    driver = shutil.which(cc[0]) or cc[0]
    st = os.stat(driver)
    version = subprocess.run([*cc, "-dumpfullversion", "-dumpmachine"], capture_output=True, timeout=30).stdout
    return f"{driver}\0{st.st_size}\0{st.st_mtime_ns}\0{platform.machine()}\0".encode() + version


def _key(cc: list[str], args: list[str]) -> tuple[str, str] | None:
    """(cache key, output path), or None if the call is not one compilation of one C file."""
    try:
        out = args[args.index("-o") + 1]
    except (ValueError, IndexError):
        return None
    sources = [a for a in args if a.endswith(".c")]
    if len(sources) != 1 or "-c" not in args:
        return None
    h = hashlib.sha256(_compiler_identity(cc))
    for a in cc + args:
        if a not in (out, sources[0]):
            h.update(a.encode() + b"\0")
    with open(sources[0], "rb") as f:
        h.update(f.read())
    return h.hexdigest(), out


def _store(obj: str, cached: str) -> None:
    try:
        os.makedirs(os.path.dirname(cached), mode=0o700, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(cached), suffix=".tmp")
        os.close(fd)
        shutil.copyfile(obj, tmp)
        os.replace(tmp, cached)  # atomic: a concurrent reader sees the whole object or none
    except OSError:
        pass  # no cache this time: the object itself is fine


def main(argv: list[str]) -> int:
    split = argv.index("--")
    cc, args = argv[:split], argv[split + 1:]
    try:
        key = _key(cc, args)
        root = cache_dir() if key is not None else None
    except (OSError, subprocess.SubprocessError):
        key = root = None
    if key is None:
        return subprocess.call(cc + args)
    digest, out = key
    cached = os.path.join(root, digest[:2], digest + ".o")
    if os.path.exists(cached):
        shutil.copyfile(cached, out)
        return 0
    code = subprocess.call(cc + args)
    if code == 0:
        _store(out, cached)
    return code


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
