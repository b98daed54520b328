"""Build every FMU into a directory (placeholder until the FMU build lands: only warms the kernel cache)."""
from __future__ import annotations

import sys

from omnimav_fmu import ModelConfig
from omnimav_fmu.codegen import load_kernels


def main(argv: list[str]) -> int:
    for config in (ModelConfig(2, 2, 2), ModelConfig(2, 2, 1), ModelConfig(1, 3)):
        load_kernels(config)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
