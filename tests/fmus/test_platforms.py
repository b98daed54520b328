"""The native FMUs' binaries on every platform (fmu_src/build/platforms.py), through the project's own
C host (c_host/).

1. Every native FMU carries linux64, win64, aarch64-linux and darwin64 binaries (FMI 3.0:
   x86_64-linux, x86_64-windows, aarch64-linux, x86_64-darwin, aarch64-darwin); each exports
   the FMI functions of its version and nothing else, and links only the platform's C library
   (read from the ELF, PE and Mach-O files by LIEF, a parser independent of the build).
   darwin64 is one universal Mach-O of an x86_64 and an arm64 slice.
2. The linux64 host runs Sim 1 on the linux64 binaries exactly as the master does
   (harness.cosim.master.run on ClosedLoopNative.ssp): the same floats, bit for bit.
3. The win64 host and DLLs under wine, the aarch64-linux host and .so under qemu-user run the
   same Sim 1 to <= 1e-9 of linux64; bad calls get the same status and message on each.
   The macOS binaries cannot run here: only their symbol tables are checked (1).

wine64, qemu-user and the aarch64 C library are installed by tools/install_test_platforms.sh
when missing (as root; otherwise the emulated tests are skipped, naming what is missing).
"""
from __future__ import annotations

import functools
import os
import re
import shutil
import subprocess
import zipfile
from collections.abc import Sequence
from pathlib import Path

import lief
import numpy as np
import pytest

from c_host.build import build_host
from c_host.plan import write_plan
from fmu_src.build.native import NATIVE_FMUS, fmi_headers
from fmu_src.build.platforms import AARCH64_LINUX, DARWIN64, FAT_ALIGN, LINUX64, PLATFORMS, WIN64, Platform, fat_macho
from harness.cosim.master import run
from harness.cosim.options import RunOptions
from harness.cosim.results import Result, read_csv

from fmu_support import ROOT

DIST = ROOT / "dist"
SSP = DIST / "ClosedLoopNative.ssp"
#: Sim 1, all 20 s, with a 10 ms step (qemu runs the aarch64 host some 30 times slower).
SIM1 = RunOptions(stop_time=20.0, step_size=1e-2, parameter_set="sim1")
#: The system's components in the plan's order, and their FMUs.
COMPONENTS = {"reference": "OmniMavReferenceNative", "controller": "OmniMavControllerNative",
              "plant": "OmniMavPlantNative"}
#: How far an emulated platform's Sim 1 may be from linux64's (issue 13).
PLATFORM_TOLERANCE = 1e-9
#: Functions that only a Model Exchange FMU exports (FMI 2.0 section 3.2).
MODEL_EXCHANGE_ONLY = {"fmi2EnterEventMode", "fmi2NewDiscreteStates", "fmi2EnterContinuousTimeMode",
                       "fmi2CompletedIntegratorStep", "fmi2SetTime", "fmi2SetContinuousStates", "fmi2GetDerivatives",
                       "fmi2GetEventIndicators", "fmi2GetContinuousStates", "fmi2GetNominalsOfContinuousStates"}
#: Architecture of each FMI 3.0 folder, as LIEF names it.
FMI3_ARCHITECTURES = {"x86_64-linux": "X86_64", "x86_64-windows": "x86_64", "aarch64-linux": "AARCH64",
                      "x86_64-darwin": "X86_64", "aarch64-darwin": "ARM64"}
#: Symbols zig's Mach-O linker defines and exports in every dylib (the image's own header and
#: the DSO handle); no code of ours.
MACHO_LINKER_SYMBOLS = {"__mh_dylib_header", "___dso_handle"}
#: Libraries a binary may link, by platform (the C library; on Windows the UCRT's API sets).
SYSTEM_LIBRARIES = {"linux64": re.compile(r"lib[cm]\.so\.6"), "aarch64-linux": re.compile(r"lib[cm]\.so\.6"),
                    "win64": re.compile(r"KERNEL32\.dll|api-ms-win-crt-[a-z]+-l1-1-0\.dll", re.IGNORECASE),
                    "darwin64": re.compile(r"/usr/lib/libSystem\.B\.dylib")}
QEMU_SYSROOT = Path("/usr/aarch64-linux-gnu")
WINE_PREFIX = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "omnimav-fmu" / "wine-prefix"
INSTALLER = ROOT / "tools" / "install_test_platforms.sh"


# ---------------------------------------------------------------------- the binaries
@functools.cache
def fmi_functions(version: int) -> frozenset[str]:
    """Every function the FMI headers of ``version`` declare for export (``FMI2_Export <type> <name>;``)."""
    text = (fmi_headers() / f"fmi{version}Functions.h").read_text()
    return frozenset(re.findall(rf"FMI{version}_Export\s+\w+TYPE\s+(\w+)\s*;", text))


def fmi2_functions() -> frozenset[str]:
    return fmi_functions(2)


def members(fmu: str, folder: str = "") -> dict[str, bytes]:
    """The ``binaries/`` members of ``dist/<folder>/<fmu>.fmu``."""
    with zipfile.ZipFile(DIST / folder / f"{fmu}.fmu") as archive:
        return {n: archive.read(n) for n in archive.namelist() if n.startswith("binaries/")}


def parse(data: bytes, work: Path, name: str):
    """LIEF's reading of one binary (written to a file first)."""
    path = work / name
    path.write_bytes(data)
    universal_or_thin_macho = data[:4] in (b"\xca\xfe\xba\xbe", b"\xcf\xfa\xed\xfe")
    return lief.MachO.parse(str(path)) if universal_or_thin_macho else lief.parse(str(path))


def exports_and_libraries(platform: Platform, name: str, data: bytes, work: Path
                          ) -> list[tuple[str, set[str], set[str]]]:
    """``[(architecture, exported names, linked libraries)]`` of the binary ``name``, one per slice."""
    binary = parse(data, work, f"binary-{platform.name}")
    if platform is WIN64:
        assert binary.header.machine == lief.PE.Header.MACHINE_TYPES.AMD64
        return [("x86_64", {e.name for e in binary.get_export().entries}, {i.name for i in binary.imports})]
    if platform is DARWIN64:
        out = []
        for i in range(binary.size):
            thin = binary.at(i)
            own = [lib.name for lib in thin.libraries if lib.command == lief.MachO.LoadCommand.TYPE.ID_DYLIB]
            assert own == [f"@rpath/{name}"], own  # the id a loader finds it by, no build path
            out.append((str(thin.header.cpu_type).rsplit(".", 1)[-1],
                        {s.name for s in thin.exported_symbols},
                        {lib.name for lib in thin.libraries if lib.command != lief.MachO.LoadCommand.TYPE.ID_DYLIB}))
        return out
    return [(str(binary.header.machine_type).rsplit(".", 1)[-1], {s.name for s in binary.exported_symbols},
             set(binary.libraries))]


FMI2_FMUS = [spec for spec in NATIVE_FMUS if spec.fmi == 2]
FMI3_FMUS = [spec for spec in NATIVE_FMUS if spec.fmi == 3]


@pytest.mark.parametrize("spec", NATIVE_FMUS, ids=lambda s: f"{s.folder or 'fmi2'}-{s.model}")
def test_every_native_fmu_carries_every_platform(spec):
    if spec.fmi == 2:
        expected = {f"binaries/{p.fmi2_folder}/{p.binary_name(spec.model)}" for p in PLATFORMS}
    else:
        expected = {f"binaries/{folder}/{p.binary_name(spec.model)}" for p in PLATFORMS for folder in p.fmi3_folders}
    assert set(members(spec.model, spec.folder)) == expected


@pytest.mark.parametrize("spec", FMI3_FMUS, ids=lambda s: s.model)
def test_every_fmi3_binary_exports_the_fmi3_functions_only_and_links_only_the_c_library(spec, tmp_path):
    required = {"fmi3InstantiateCoSimulation", "fmi3DoStep", "fmi3GetFloat64", "fmi3SetFloat64", "fmi3FreeInstance"}
    found = {}
    for p in PLATFORMS:
        for folder in p.fmi3_folders:
            name = p.binary_name(spec.model)
            ((arch, exported, libraries),) = exports_and_libraries(
                p, name, members(spec.model, spec.folder)[f"binaries/{folder}/{name}"], tmp_path)
            assert arch == FMI3_ARCHITECTURES[folder]
            names = {n.removeprefix("_") for n in exported - MACHO_LINKER_SYMBOLS} if p is DARWIN64 else exported
            assert required <= names <= fmi_functions(3), (folder, sorted(names - fmi_functions(3)))
            assert all(SYSTEM_LIBRARIES[p.name].fullmatch(lib) for lib in libraries), (folder, libraries)
            found[folder] = frozenset(names)
    assert len(set(found.values())) == 1, "the platforms export different functions"


@pytest.mark.parametrize("spec", FMI2_FMUS, ids=lambda s: s.model)
def test_every_binary_exports_the_fmi_functions_only_and_links_only_the_c_library(spec, tmp_path):
    required = fmi2_functions() - MODEL_EXCHANGE_ONLY
    architectures = {"linux64": ["X86_64"], "aarch64-linux": ["AARCH64"], "win64": ["x86_64"],
                     "darwin64": ["X86_64", "ARM64"]}
    found = {}
    for p in PLATFORMS:
        name = p.binary_name(spec.model)
        slices = exports_and_libraries(p, name, members(spec.model)[f"binaries/{p.fmi2_folder}/{name}"], tmp_path)
        assert [arch for arch, _, _ in slices] == architectures[p.name]
        for arch, exported, libraries in slices:
            names = {n.removeprefix("_") for n in exported - MACHO_LINKER_SYMBOLS} if p is DARWIN64 else exported
            assert required <= names <= fmi2_functions(), (p.name, arch, sorted(names ^ required))
            assert all(SYSTEM_LIBRARIES[p.name].fullmatch(lib) for lib in libraries), (p.name, arch, libraries)
            found[(p.name, arch)] = names
    assert len(set(map(frozenset, found.values()))) == 1, "the platforms export different functions"


def test_darwin64_is_one_universal_binary_with_aligned_slices(tmp_path):
    data = members("OmniMavPlantNative")[f"binaries/darwin64/{DARWIN64.binary_name('OmniMavPlantNative')}"]
    words = [int.from_bytes(data[i:i + 4], "big") for i in range(0, 8 + 20 * 2, 4)]
    assert words[:2] == [0xCAFEBABE, 2]
    for k in range(2):
        cpu_type, _, offset, size, align = words[2 + 5 * k: 7 + 5 * k]
        assert align == FAT_ALIGN and offset % (1 << FAT_ALIGN) == 0
        thin = data[offset:offset + size]
        assert int.from_bytes(thin[:4], "little") == 0xFEEDFACF and int.from_bytes(thin[4:8], "little") == cpu_type
    assert fat_macho([data[words[4]:words[4] + words[5]], data[words[9]:words[9] + words[10]]]) == data
    with pytest.raises(ValueError, match="not a 64-bit Mach-O"):
        fat_macho([b"\x7fELF" + bytes(60)])


# ---------------------------------------------------------------------- running them
def _missing_tools() -> list[str]:
    missing = [] if shutil.which("wine64") or Path("/usr/lib/wine/wine64").is_file() else ["wine64"]
    missing += [] if shutil.which("qemu-aarch64") else ["qemu-user"]
    return missing + ([] if (QEMU_SYSROOT / "lib" / "ld-linux-aarch64.so.1").exists() else ["libc6-arm64-cross"])


@pytest.fixture(scope="module")
def emulators() -> None:
    """wine64 and qemu-user present: installed by tools/install_test_platforms.sh when missing."""
    if _missing_tools() and os.geteuid() == 0:
        subprocess.run(["bash", str(INSTALLER)], check=True, timeout=900)
    if _missing_tools():
        pytest.skip(f"missing {', '.join(_missing_tools())} (run {INSTALLER.relative_to(ROOT)} as root)")


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("platforms")


@pytest.fixture(scope="module")
def plan(work: Path) -> Path:
    return write_plan(SSP, SIM1, work / "sim1.plan")


@pytest.fixture(scope="module")
def master_sim1() -> Result:
    result = run(SSP, SIM1)
    assert result.ok, result.message
    return result


def wine() -> str:
    return shutil.which("wine64") or "/usr/lib/wine/wine64"


def launcher(platform: Platform) -> tuple[list[str], dict[str, str]]:
    """The command prefix and environment that run ``platform``'s executables here."""
    environment = dict(os.environ)
    if platform is WIN64:
        # a prefix of the tests' own (wine creates it on first use: ~30 s, 0.7 GB), kept between runs;
        # wine makes the prefix's folder but not its parents (a new machine has no ~/.cache/omnimav-fmu)
        WINE_PREFIX.parent.mkdir(parents=True, exist_ok=True)
        environment.update(WINEPREFIX=str(WINE_PREFIX), WINEDEBUG="-all", DISPLAY="")
        return [wine()], environment
    if platform is AARCH64_LINUX:
        return ["qemu-aarch64", "-L", str(QEMU_SYSROOT)], environment
    return [], environment


def extract_binaries(platform: Platform, work: Path) -> list[Path]:
    """The components' binaries for ``platform``, extracted from dist/ (plan order)."""
    out = []
    for fmu in COMPONENTS.values():
        member = f"binaries/{platform.fmi2_folder}/{platform.binary_name(fmu)}"
        with zipfile.ZipFile(DIST / f"{fmu}.fmu") as archive:
            out.append(Path(archive.extract(member, work / fmu)))
    return out


@functools.cache
def host(platform: Platform, work: Path) -> Path:
    """The C host built for ``platform`` (once per test module's work directory)."""
    return build_host(work / "hosts", platform)


def run_host(platform: Platform, work: Path, arguments: Sequence[str]) -> str:
    """Run the host built for ``platform`` with ``arguments``; its standard output."""
    prefix, environment = launcher(platform)
    done = subprocess.run([*prefix, str(host(platform, work)), *arguments], capture_output=True, text=True, timeout=600,
                          env=environment)
    assert done.returncode == 0, f"{platform.name} host failed ({done.returncode}):\n{done.stdout}\n{done.stderr}"
    return done.stdout


def host_sim1(platform: Platform, work: Path, plan: Path) -> Result:
    """Sim 1 of the host and binaries of ``platform``."""
    out = work / f"{platform.name}.csv"
    run_host(platform, work, ["run", str(plan), repr(SIM1.step_size), repr(SIM1.stop_time), str(out),
                              *map(str, extract_binaries(platform, work))])
    return read_csv(out)


@pytest.fixture(scope="module")
def linux64_sim1(work, plan) -> Result:
    return host_sim1(LINUX64, work, plan)


def test_linux64_host_equals_the_master_bit_for_bit(linux64_sim1, master_sim1):
    assert linux64_sim1.columns == master_sim1.columns
    assert np.array_equal(linux64_sim1.time, master_sim1.time)
    assert np.array_equal(linux64_sim1.values, master_sim1.values)


@pytest.mark.parametrize("platform", [WIN64, AARCH64_LINUX], ids=lambda p: p.name)
def test_emulated_platform_runs_sim1_like_linux64(platform, emulators, work, plan, linux64_sim1):
    result = host_sim1(platform, work, plan)
    assert result.columns == linux64_sim1.columns
    assert np.array_equal(result.time, linux64_sim1.time)
    difference = np.abs(result.values - linux64_sim1.values).max()
    print(f"{platform.name}: max |Sim 1 - linux64| = {difference:.3g}")
    assert difference <= PLATFORM_TOLERANCE


def bad_calls(platform: Platform, work: Path, fmu: str) -> list[list[str]]:
    """``[call, status, message]`` of the host's bad calls on ``fmu``'s binary for ``platform``."""
    from fmpy import read_model_description

    md = read_model_description(str(DIST / f"{fmu}.fmu"))
    real_input = next(v for v in md.modelVariables if v.causality == "input" and v.type == "Real")
    member = f"binaries/{platform.fmi2_folder}/{platform.binary_name(fmu)}"
    with zipfile.ZipFile(DIST / f"{fmu}.fmu") as archive:
        binary = archive.extract(member, work / "badcalls" / fmu)
    text = run_host(platform, work, ["badcalls", binary, md.guid, "", str(real_input.valueReference)])
    return [line.split("\t") for line in text.splitlines()]


@pytest.mark.parametrize("fmu", ["OmniMavPlantNative", "OmniMavControllerNative"])
def test_bad_calls_get_the_same_error_and_message_on_every_platform(fmu, emulators, work):
    linux = bad_calls(LINUX64, work, fmu)
    statuses = {call: status for call, status, _ in linux}
    assert statuses["fmi2SetReal(input, NaN)"] == statuses["fmi2DoStep(h = 0)"] == "Error"
    assert statuses["fmi2GetReal(unknown vr)"] == statuses["fmi2Instantiate(wrong GUID)"] == "Error"
    assert all(message for _, status, message in linux if status == "Error")
    assert any("nan" in message for _, _, message in linux)
    for platform in (WIN64, AARCH64_LINUX):
        assert bad_calls(platform, work, fmu) == linux, platform.name


def test_the_fmu_reference_lists_every_platform_folder():
    from harness.report.docs_reference import fmu_reference

    text = fmu_reference(DIST / "OmniMavPlantNative.fmu").text
    folders = ", ".join(f"`{p.fmi2_folder}`" for p in sorted(PLATFORMS, key=lambda p: p.fmi2_folder))
    assert f"| platforms (`binaries/`) | {folders} |" in text
