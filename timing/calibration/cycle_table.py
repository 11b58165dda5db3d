"""Cycles per executed instruction: the Cortex-M4 TRM's cycle table, applied to counts.

QEMU counts instructions exactly but models no pipeline, so cycles come from this stated table
(ARM Cortex-M4 Technical Reference Manual r0p1, table 3-1 "Cortex-M4 instruction set summary"
and the FPU chapter's instruction table; zero wait states):
    data processing, MUL/MLA/MLS, long multiplies, IT, NOP, FP add/sub/mul/abs/neg/compare/
    convert/move, VMRS/VMSR                                              1
    SDIV/UDIV (2 to 12, by operands)                                     7, the midpoint
    single loads and stores (LDR*, STR*, VLDR, VSTR)                     2; 1 when the one
        before it in the code is also a single load or store (the TRM: neighbouring loads
        and stores pipeline their address and data phases)
    LDRD/STRD                                                            3
    LDM/STM/PUSH/POP/VLDM/VSTM/VPUSH/VPOP, N 32-bit registers            1 + N
    VMOV between two core registers and FP registers                     2
    VMLA/VMLS/VNMLA/VNMLS/VFMA/VFMS/VFNMA/VFNMS                          3
    VDIV.F32, VSQRT.F32                                                  14
    TBB/TBH                                                              2
    every transfer of control (a branch taken, a POP or LDR of pc)       + P, P = 2 (the TRM:
        1 to 3 by the target's alignment and width)
What it misses: flash wait states (the F405's ART accelerator hides most of them in loops),
the pipelining exceptions the TRM lists, and on the Cortex-M7 (which has no public cycle
table; the same table is used) dual issue, branch prediction and single-cycle loads, so the
M7's cycles are overestimated (ARM's CoreMark/MHz puts the M7 about 1.5x ahead per clock).
Double precision (F64) instructions are counted at their F32 cost and flagged.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

PIPELINE_REFILL_CYCLES = 2
"""P of the TRM: the cycles a transfer of control adds (1 to 3; the midpoint)."""
DIVIDE_CYCLES = 7
"""SDIV/UDIV: 2 to 12 cycles by operands; the midpoint."""
CONDITIONS = frozenset(
    "eq ne cs hs cc lo mi pl vs vc hi ls ge lt gt le al".split()
)  # a condition suffix, as objdump writes it inside an IT block or on a branch

SINGLE_CYCLE = frozenset(
    """adc add adr and asr bfc bfi bic clz cmn cmp eor lsl lsr mla mls mov movt movw mul mvn
    neg nop orn orr rbit rev rev16 revsh ror rrx rsb sbc sbfx smlal smull ssat sub
    sxtb sxth teq tst ubfx umlal umull usat uxtb uxth uxtab uxtah sxtab sxtah it ite itt itee
    itet itte ittt iteee iteet itete itett ittee ittet ittte itttt
    vabs vadd vcmp vcmpe vcvt vcvtr vmov vmrs vmsr vmul vneg vnmul vsub vsel vseleq vselge vselgt
    vselvs vmaxnm vminnm vrinta vrintm vrintn vrintp vrintr vrintx vrintz vcvta vcvtm vcvtn
    vcvtp dmb dsb isb b bl blx bx cbz cbnz""".split()
)
"""1 cycle before any refill (branches: + P when taken, counted by the plugin)."""
FP_MULTIPLY_ACCUMULATE = frozenset("vmla vmls vnmla vnmls vfma vfms vfnma vfnms".split())
FP_DIVIDE_SQRT = frozenset(("vdiv", "vsqrt"))
SINGLE_LOADS_STORES = frozenset(
    "ldr ldrb ldrh ldrsb ldrsh ldrex str strb strh strex vldr vstr".split()
)
DOUBLE_LOADS_STORES = frozenset(("ldrd", "strd"))
MULTIPLE = frozenset(
    """ldm ldmia ldmfd ldmdb ldmea stm stmia stmea stmdb stmfd push pop
    vldm vldmia vldmdb vstm vstmia vstmdb vpush vpop""".split()
)
TABLE_BRANCHES = frozenset(("tbb", "tbh"))
KNOWN = (
    SINGLE_CYCLE
    | FP_MULTIPLY_ACCUMULATE
    | FP_DIVIDE_SQRT
    | SINGLE_LOADS_STORES
    | DOUBLE_LOADS_STORES
    | MULTIPLE
    | TABLE_BRANCHES
    | {"udiv", "sdiv"}
)
_REGISTER_RANGE = re.compile(r"([rsd])(\d+)-[rsd](\d+)")


@dataclass(frozen=True)
class Instruction:
    """One instruction of the disassembly: its address, mnemonic as objdump writes it
    ("ldr.w", "vfma.f32", "bne.n"), operands, and the function it belongs to."""

    address: int
    mnemonic: str
    operands: str
    function: str

    @property
    def base(self) -> str:
        """The mnemonic without width qualifier, data type, condition or set-flags suffix."""
        return base_mnemonic(self.mnemonic)

    @property
    def double_precision(self) -> bool:
        """An F64 FP operation (or a double register move)."""
        return ".f64" in self.mnemonic or (self.base.startswith("v") and "d" in _fp_regs(self))


def _fp_regs(instruction: Instruction) -> str:
    """The letters of the FP registers an FP data instruction names ("sd" for s0, d1)."""
    if instruction.base in MULTIPLE | {"vldr", "vstr", "vmov", "vmrs", "vmsr"}:
        return ""  # loads, stores and moves of d registers move bits, not doubles
    return "".join(sorted(set(re.findall(r"\b([sd])\d+", instruction.operands))))


def base_mnemonic(mnemonic: str) -> str:
    """ "ldr.w" -> "ldr", "bne.n" -> "b", "addseq" -> "add", "vmovgt.f32" -> "vmov"; a
    mnemonic this table does not know is returned as it is (instruction_cycles refuses it)."""
    name = mnemonic.split(".")[0].lower()
    for candidate in _candidates(name):
        if candidate in KNOWN:
            return candidate
    return name


def _candidates(name: str) -> tuple[str, ...]:
    """name, without a condition, without a set-flags s, without both."""
    out = [name]
    if name[-2:] in CONDITIONS:
        out.append(name[:-2])
    for stem in tuple(out):
        if stem.endswith("s"):
            out.append(stem[:-1])
    return tuple(out)


def register_count(operands: str) -> int:
    """32-bit registers in a register list "{r4, r5, lr}", "{s16-s23}", "{d8-d9}" (d: 2)."""
    inside = operands[operands.find("{") + 1 : operands.find("}")]
    count = 0
    for item in (part.strip() for part in inside.split(",") if part.strip()):
        ranged = _REGISTER_RANGE.fullmatch(item)
        if ranged:
            width = 2 if ranged.group(1) == "d" else 1
            count += width * (int(ranged.group(3)) - int(ranged.group(2)) + 1)
        else:
            count += 2 if item.startswith("d") else 1
    return count


def instruction_cycles(instruction: Instruction, after_load_store: bool) -> int:
    """Cycles of one execution before any refill (the table above); after_load_store: the
    instruction before it in the code is a single load or store. ValueError for a mnemonic
    the table does not know, naming it and where it is."""
    base = instruction.base
    if base in SINGLE_LOADS_STORES:
        return 1 if after_load_store else 2
    if base in SINGLE_CYCLE:
        if base == "vmov" and _two_core(instruction):
            return 2
        return 1
    if base in FP_MULTIPLY_ACCUMULATE:
        return 3
    if base in FP_DIVIDE_SQRT:
        return 14
    if base in DOUBLE_LOADS_STORES:
        return 3
    if base in MULTIPLE:
        return 1 + register_count(instruction.operands)
    if base in TABLE_BRANCHES:
        return 2
    if base in ("sdiv", "udiv"):
        return DIVIDE_CYCLES
    raise ValueError(
        f"cycle table: unknown instruction {instruction.mnemonic!r} at "
        f"0x{instruction.address:x} in {instruction.function}"
    )


def _two_core(instruction: Instruction) -> bool:
    return len(re.findall(r"\br\d+|\b(?:ip|lr|fp|sl)\b", instruction.operands)) >= 2


def is_single_load_store(instruction: Instruction) -> bool:
    return instruction.base in SINGLE_LOADS_STORES
