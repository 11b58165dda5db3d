"""Run a harness on an emulated board and price its counted regions with the cycle table.

The firmware runs under QEMU (TCG, one vCPU, semihosting) with the instruction-count plugin;
each region between calib_begin() and calib_end() comes back as exact per-instruction counts
(executed, taken), which `region_cost` turns into cycles with cycle_table, flagging any double
precision work (F64 instructions, or instructions of a soft-float or double libm routine).
"""

from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass
from pathlib import Path

from quadcosim.errors import SetupError
from quadcosim.timing.calibration.cycle_table import (
    PIPELINE_REFILL_CYCLES,
    Instruction,
    instruction_cycles,
    is_single_load_store,
)
from quadcosim.timing.calibration.toolchain import Core, Toolchain, run_tool

EMULATOR_TIMEOUT_S = 600.0
_LINE = re.compile(r"^\s*([0-9a-f]+):\s+(\S+)\s*(.*)$")
_FUNCTION = re.compile(r"^[0-9a-f]+ <(.+)>:$")
_DOUBLE_ROUTINE = re.compile(
    r"^(__aeabi_d\w*|__\w*df\w*|__ieee754_\w*[^f]|__kernel_\w*[^f]|"
    r"(sqrt|fabs|sin|cos|tan|asin|acos|atan|atan2|hypot|exp|log|pow|floor|ceil|fmod))$"
)
"""Soft-float double routines and double-precision libm functions (their float twins end in
f: sqrtf, __ieee754_sqrtf)."""


@dataclass(frozen=True)
class RegionCost:
    """One counted region: instructions executed, cycles by the table, transfers of control,
    and the instructions that did double precision work (should be 0)."""

    instructions: int
    cycles: int
    taken: int
    double_precision: int


def disassemble(tools: Toolchain, elf: Path) -> dict[int, Instruction]:
    """Every instruction of the ELF's code by address (objdump; data words are harmless: only
    executed addresses are looked up)."""
    text = run_tool([tools.objdump, "-d", "--no-show-raw-insn", str(elf)], "disassembling")
    instructions: dict[int, Instruction] = {}
    function = "?"
    for line in text.splitlines():
        header = _FUNCTION.match(line)
        if header:
            function = header.group(1)
            continue
        match = _LINE.match(line)
        if match:
            address = int(match.group(1), 16)
            operands = match.group(3).split("@")[0].split(";")[0].strip()
            instructions[address] = Instruction(address, match.group(2), operands, function)
    return instructions


def symbol_address(tools: Toolchain, elf: Path, name: str) -> int:
    """The address of a symbol of the ELF (SetupError when it has none)."""
    for line in run_tool([tools.nm, str(elf)], "reading symbols").splitlines():
        fields = line.split()
        if len(fields) == 3 and fields[2] == name:
            return int(fields[0], 16)
    raise SetupError(f"{elf.name} has no symbol {name}")


def text_range(tools: Toolchain, elf: Path) -> tuple[int, int]:
    """(start, end) of the ELF's .text section."""
    for line in run_tool([tools.objdump, "-h", str(elf)], "reading sections").splitlines():
        fields = line.split()
        if len(fields) > 3 and fields[1] == ".text":
            start = int(fields[3], 16)
            return start, start + int(fields[2], 16)
    raise SetupError(f"{elf.name} has no .text section")


def run_firmware(
    tools: Toolchain, core: Core, elf: Path, plugin: Path, folder: Path
) -> tuple[list[dict[int, tuple[int, int]]], list[str]]:
    """Run `elf` on the core's board: (per region, address -> (executed, taken)) and the lines
    the harness printed. SetupError when QEMU fails or the harness did not end cleanly."""
    start, end = text_range(tools, elf)
    begin = symbol_address(tools, elf, "calib_begin")
    finish = symbol_address(tools, elf, "calib_end")
    counts = folder / f"{elf.stem}.counts"
    console = folder / f"{elf.stem}.console"
    plugin_arguments = f"text={start:x}:{end:x},begin={begin:x},end={finish:x},out={counts}"
    command = [
        tools.qemu,
        "-M",
        core.board,
        "-nographic",
        "-monitor",
        "none",
        "-serial",
        "none",
        "-chardev",
        f"file,id=console,path={console}",
        "-semihosting-config",
        "enable=on,target=native,chardev=console",
        "-kernel",
        str(elf),
        "-plugin",
        f"{plugin},{plugin_arguments}",
    ]
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=EMULATOR_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        raise SetupError(f"{elf.name} on {core.board} ran over {EMULATOR_TIMEOUT_S:g} s") from None
    if done.returncode != 0:
        raise SetupError(
            f"{elf.name} on {core.board}: QEMU exit {done.returncode}: "
            f"{(done.stderr or done.stdout).strip()[-1000:]}"
        )
    return parse_counts(counts.read_text()), console.read_text().splitlines()


def parse_counts(text: str) -> list[dict[int, tuple[int, int]]]:
    """The plugin's file: per region, address -> (executed, taken)."""
    regions: list[dict[int, tuple[int, int]]] = []
    current: dict[int, tuple[int, int]] | None = None
    for line in text.splitlines():
        if line.startswith("region "):
            current = {}
        elif line == "end":
            assert current is not None
            regions.append(current)
            current = None
        elif current is not None:
            address, executed, taken = line.split()
            current[int(address, 16)] = (int(executed), int(taken))
    return regions


class RegionPricer:
    """Prices regions of one ELF: each executed instruction's cycles by the cycle table,
    worked out once per address (ValueError for an executed address that is not an
    instruction of the disassembly, or an instruction the table does not know).

    Double precision work is a soft-float or double libm routine's instruction, or an F64
    instruction; with double_fpu (a core whose FPU does double precision) an F64 instruction
    inside a float libm function (sinf, atan2f: newlib uses the FPU's doubles there) is not.
    """

    def __init__(self, instructions: dict[int, Instruction], double_fpu: bool = False) -> None:
        self.instructions = instructions
        self.double_fpu = double_fpu
        addresses = sorted(instructions)
        self._previous = dict(zip(addresses[1:], addresses[:-1], strict=True))
        self._priced: dict[int, tuple[int, bool]] = {}

    def _price(self, address: int) -> tuple[int, bool]:
        """(cycles per execution, whether it is double precision work) of one address."""
        instruction = self.instructions.get(address)
        if instruction is None:
            raise ValueError(f"executed address 0x{address:x} is no instruction of the ELF")
        before = self.instructions.get(self._previous.get(address, -1))
        after_load_store = before is not None and is_single_load_store(before)
        in_float_function = self.double_fpu and instruction.function.endswith("f")
        double = bool(_DOUBLE_ROUTINE.match(instruction.function)) or (
            instruction.double_precision and not in_float_function
        )
        return instruction_cycles(instruction, after_load_store), double

    def cost(self, counts: dict[int, tuple[int, int]]) -> RegionCost:
        """The cycles of one region's counts."""
        executed_total = cycles = taken_total = double = 0
        priced = self._priced
        for address, (executed, taken) in counts.items():
            if address not in priced:
                priced[address] = self._price(address)
            per_execution, is_double = priced[address]
            cycles += executed * per_execution + taken * PIPELINE_REFILL_CYCLES
            executed_total += executed
            taken_total += taken
            double += executed if is_double else 0
        return RegionCost(executed_total, cycles, taken_total, double)
