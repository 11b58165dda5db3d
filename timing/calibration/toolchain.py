"""The calibration's tools: the Arm cross compiler, QEMU, a host C compiler; the emulated cores.

`find_toolchain` finds them on PATH or raises SetupError saying what to install (Debian and
Ubuntu: `apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm gcc`).
`build_plugin` compiles the instruction-count plugin (c/insn_count_plugin.c) for this QEMU;
`build_firmware` cross-compiles a harness for one emulated core.
"""

from __future__ import annotations

import shutil
import subprocess
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

from quadcosim.errors import SetupError

APT_PACKAGES = "gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm gcc"
C_SOURCES = Path(str(files("quadcosim.timing.calibration").joinpath("c")))
"""The harness, start-up, linker scripts and plugin sources (ours; BSD-2-Clause), a folder of
the installed package."""
COMMON_CFLAGS = (
    "-mthumb",
    "-mfloat-abi=hard",
    "-O2",
    "-fsingle-precision-constant",
    "-ffunction-sections",
    "-fdata-sections",
    "-w",  # OSQP's own sources warn; ours are warning-free under OWN_SOURCE_WARNINGS
)
OWN_SOURCE_WARNINGS = ("-Wall", "-Wextra", "-Wpedantic", "-Werror")
"""What our C (harnesses, start-up, plugin) compiles clean under (tests/timing/calibration)."""
LINK_FLAGS = ("-nostartfiles", "--specs=nano.specs", "-Wl,--gc-sections")
BUILD_TIMEOUT_S = 600.0


@dataclass(frozen=True)
class Core:
    """An emulated core: the target it calibrates, the QEMU board, compiler flags, memory map,
    and whether its FPU does double precision (then newlib's float functions may use it)."""

    name: str
    target: str
    board: str
    cflags: tuple[str, ...]
    linker_script: str
    double_fpu: bool = False


CORES = (
    Core(
        "cortex-m4f",
        "stm32f405",
        "netduinoplus2",
        ("-mcpu=cortex-m4", "-mfpu=fpv4-sp-d16"),
        "netduinoplus2.ld",
    ),
    Core(
        "cortex-m7",
        "stm32h743",
        "mps2-an500",
        ("-mcpu=cortex-m7", "-mfpu=fpv5-d16"),
        "mps2.ld",
        double_fpu=True,
    ),
)
"""The STM32F405's Cortex-M4F on QEMU's netduinoplus2 (an STM32F405 board); the STM32H743's
Cortex-M7 (double-precision FPU) on QEMU's mps2-an500 (QEMU has no STM32H7 board)."""


@dataclass(frozen=True)
class Toolchain:
    """Paths of the tools the calibration runs."""

    cross_gcc: str
    objdump: str
    nm: str
    qemu: str
    host_gcc: str


def find_toolchain() -> Toolchain:
    """The tools on PATH; SetupError naming what is missing and what to install."""
    names = {
        "cross_gcc": "arm-none-eabi-gcc",
        "objdump": "arm-none-eabi-objdump",
        "nm": "arm-none-eabi-nm",
        "qemu": "qemu-system-arm",
        "host_gcc": "gcc",
    }
    found = {key: shutil.which(tool) for key, tool in names.items()}
    missing = [names[key] for key, path in found.items() if path is None]
    if missing:
        raise SetupError(
            f"timing calibrate needs {', '.join(missing)} on PATH; on Debian or Ubuntu: "
            f"apt-get install {APT_PACKAGES}"
        )
    return Toolchain(**{key: str(path) for key, path in found.items()})


def run_tool(command: list[str], what: str, cwd: Path | None = None) -> str:
    """Run a build tool; SetupError with its output when it fails."""
    try:
        done = subprocess.run(
            command, cwd=cwd, capture_output=True, text=True, timeout=BUILD_TIMEOUT_S
        )
    except subprocess.TimeoutExpired:
        raise SetupError(f"{what}: {command[0]} did not finish in {BUILD_TIMEOUT_S:g} s") from None
    if done.returncode != 0:
        output = (done.stderr or done.stdout).strip()[-2000:]
        raise SetupError(f"{what} failed (exit {done.returncode}):\n{output}")
    return done.stdout


def build_plugin(tools: Toolchain, folder: Path) -> Path:
    """The instruction-count plugin, compiled into `folder` for this machine's QEMU."""
    plugin = folder / "insn_count_plugin.so"
    flags = ["-shared", "-fPIC", "-O2", *OWN_SOURCE_WARNINGS, "-fvisibility=hidden"]
    source = C_SOURCES / "insn_count_plugin.c"
    run_tool([tools.host_gcc, *flags, "-o", str(plugin), str(source)], "building the QEMU plugin")
    return plugin


def build_firmware(
    tools: Toolchain,
    core: Core,
    sources: list[Path],
    include_dirs: list[Path],
    elf: Path,
    defines: tuple[str, ...] = (),
) -> Path:
    """Cross-compile `sources` with the harness's start-up for `core` into `elf` (`defines`:
    more -D flags, e.g. a solver's single-precision switch)."""
    command = [
        tools.cross_gcc,
        *core.cflags,
        *COMMON_CFLAGS,
        *defines,
        *(f"-I{folder}" for folder in (*include_dirs, C_SOURCES)),
        *(str(source) for source in sources),
        str(C_SOURCES / "startup.c"),
        *LINK_FLAGS,
        f"-L{C_SOURCES}",
        f"-T{C_SOURCES / core.linker_script}",
        "-lm",
        "-o",
        str(elf),
    ]
    run_tool(command, f"cross-compiling {elf.name} for {core.name}")
    return elf
