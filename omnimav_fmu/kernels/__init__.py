"""The numeric kernels of a vehicle configuration: derived with sympy, printed as Python and C, cached, loaded.

Modules, each importing only those listed before it:

- :mod:`.derivation`: the Euler–Lagrange model in sympy (generation time only);
- :mod:`.spec`: the kernels, their arguments and their symbolic outputs;
- :mod:`.python_source`, :mod:`.c_header`, :mod:`.c_source`: the emitters (``c/`` holds the C's
  hand-written part: the dynamics and every behaviour of the FMUs' models, written once);
- :mod:`.compiler`: the C source to a shared library;
- :mod:`.cache`: file names, lookup, generation, the Python kernels' import;
- :mod:`.compiled`: the ctypes front of the library, or None for the pure-Python path;
- :mod:`.models`: the ctypes fronts of the models' C (plant, reference, law, sampled controller).
"""
from .cache import BUNDLED_DIR, cache_dir, kernel_filename, kernel_path, load_kernels
from .compiled import CompiledKernels, load_compiled
from .spec import KERNEL_ARGUMENTS

__all__ = ["BUNDLED_DIR", "KERNEL_ARGUMENTS", "CompiledKernels", "cache_dir", "kernel_filename", "kernel_path",
           "load_compiled", "load_kernels"]
