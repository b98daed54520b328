"""Find, generate and load the kernels of one vehicle configuration.

The symbolic model (:mod:`.derivation`) is turned once into a plain-Python module of
straight-line functions (common subexpressions eliminated, ``math`` only) and a C source, written
to a cache and imported from there afterwards. The evaluation path never imports sympy.

Lookup order for a configuration's kernel module:

1. ``omnimav_fmu/_kernels/`` (the FMU build bundles generated kernels there),
2. the cache directory: ``$OMNIMAV_KERNEL_CACHE`` or ``~/.cache/omnimav_fmu``,
3. derive and generate (seconds), then write to the cache.

File names carry a hash of the sources that determine the generated code, so a change to any
of them regenerates instead of loading stale code.
"""
from __future__ import annotations

import hashlib
import importlib.util
import os
import tempfile
from pathlib import Path
from types import ModuleType

from ..config import ModelConfig
from .c_header import C_DIR
from .c_source import generate_c_source
from .compiler import compile_library
from .python_source import generate_source
from .spec import kernel_expressions

_KERNELS_DIR = Path(__file__).resolve().parent
BUNDLED_DIR = _KERNELS_DIR.parent / "_kernels"
_GENERATOR_SOURCES = (*(_KERNELS_DIR.parent / f"{name}.py" for name in ("config", "limits", "names", "params", "reference")),
                      *(_KERNELS_DIR / f"{name}.py" for name in ("derivation", "spec", "python_source", "c_header",
                                                                 "c_source")),
                      *sorted(C_DIR.glob("*.[ch]")))


def source_hash() -> str:
    """Hash of the sources that determine the generated code."""
    digest = hashlib.sha256()
    for path in _GENERATOR_SOURCES:
        digest.update(path.read_bytes())
    return digest.hexdigest()[:12]


def kernel_filename(config: ModelConfig) -> str:
    """File name of the kernel module of ``config`` for the current sources."""
    return f"kernels_{config.key}_{source_hash()}.py"


def cache_dir() -> Path:
    """Directory where generated kernels are cached."""
    env = os.environ.get("OMNIMAV_KERNEL_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "omnimav_fmu"


def _import_file(path: Path, name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _write_atomically(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    with os.fdopen(fd, "w") as handle:
        handle.write(text)
    os.replace(tmp, path)


def write_kernels(config: ModelConfig, directory: Path) -> Path:
    """Generate the kernels of ``config`` into ``directory``; return the Python module's path.

    Writes the Python module and the C source from one derivation, and compiles the C source
    to a shared library next to them where a C compiler is available
    (:mod:`.compiler`).
    """
    directory.mkdir(parents=True, exist_ok=True)
    expressions = kernel_expressions(config)
    target = directory / kernel_filename(config)
    _write_atomically(target, generate_source(config, source_hash(), expressions))
    c_path = target.with_suffix(".c")
    _write_atomically(c_path, generate_c_source(config, expressions))
    compile_library(c_path)
    return target


_LOADED: dict[ModelConfig, ModuleType] = {}


def kernel_path(config: ModelConfig) -> Path:
    """Path of the Python kernel module of ``config``, generating and caching it if needed."""
    filename = kernel_filename(config)
    for directory in (BUNDLED_DIR, cache_dir()):
        path = directory / filename
        if path.is_file():
            return path
    return write_kernels(config, cache_dir())


def load_kernels(config: ModelConfig) -> ModuleType:
    """Return the Python kernel module of ``config``, generating and caching it if needed."""
    if config not in _LOADED:
        _LOADED[config] = _import_file(kernel_path(config), f"{__package__.rpartition('.')[0]}._kernels_{config.key}")
    return _LOADED[config]
