"""Compile a generated kernel source into a shared library with the system's C compiler."""
from __future__ import annotations

import os
import shutil
import sys
import subprocess
import tempfile
from pathlib import Path


def library_path(c_path: Path) -> Path:
    """Path of the shared library compiled from ``c_path``."""
    return c_path.with_suffix(".so")


def compile_library(c_path: Path) -> Path | None:
    """Compile ``c_path`` into a shared library beside it; None when no compiler works."""
    compiler = os.environ.get("CC", "cc")
    if shutil.which(compiler) is None:
        return None
    target = library_path(c_path)
    fd, tmp = tempfile.mkstemp(dir=c_path.parent, suffix=".so.tmp")
    os.close(fd)
    # ELF: calls between the library's own functions bind to them, never to a symbol of the same
    # name loaded before (a host's, or libc's)
    local = ["-Wl,-Bsymbolic"] if sys.platform.startswith("linux") else []
    result = subprocess.run([compiler, "-O2", "-shared", "-fPIC", *local, "-o", tmp, str(c_path), "-lm"],
                            capture_output=True, text=True)
    if result.returncode != 0:
        os.unlink(tmp)
        return None
    os.replace(tmp, target)
    return target

