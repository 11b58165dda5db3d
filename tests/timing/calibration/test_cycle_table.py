"""The cycle table: mnemonics as objdump writes them, to the Cortex-M4 TRM's cycles."""

from __future__ import annotations

import pytest

from quadcosim.timing.calibration.cycle_table import (
    Instruction,
    base_mnemonic,
    instruction_cycles,
    register_count,
)


def insn(mnemonic: str, operands: str = "", function: str = "f") -> Instruction:
    return Instruction(0x100, mnemonic, operands, function)


@pytest.mark.parametrize(
    "mnemonic, base",
    [
        ("ldr.w", "ldr"),
        ("bne.n", "b"),
        ("bls.n", "b"),
        ("bl", "bl"),
        ("bics", "bic"),
        ("lsls", "lsl"),
        ("movs", "mov"),
        ("addseq", "add"),
        ("vmovgt.f32", "vmov"),
        ("vfma.f32", "vfma"),
        ("ldrh", "ldrh"),
        ("ldmia.w", "ldmia"),
        ("itete", "itete"),
    ],
)
def test_mnemonics_lose_their_width_type_condition_and_flags(mnemonic, base) -> None:
    assert base_mnemonic(mnemonic) == base


def test_register_lists_count_32_bit_registers() -> None:
    assert register_count("{r4, r5, r6, lr}") == 4
    assert register_count("{s16-s23}") == 8
    assert register_count("{d8-d9}") == 4
    assert register_count("sp!, {r4-r7, pc}") == 5


@pytest.mark.parametrize(
    "mnemonic, operands, after_load_store, cycles",
    [
        ("adds", "r0, r1, r2", False, 1),
        ("mul", "r0, r1, r2", False, 1),
        ("ldr.w", "r3, [r3, #128]", False, 2),
        ("ldr.w", "r3, [r3, #128]", True, 1),
        ("vldr", "s15, [r3]", False, 2),
        ("ldrd", "r2, r3, [r0]", False, 3),
        ("push", "{r4, r5, r6, lr}", False, 5),
        ("vpush", "{s16-s19}", False, 5),
        ("vmla.f32", "s0, s1, s2", False, 3),
        ("vfma.f32", "s0, s1, s2", False, 3),
        ("vdiv.f32", "s0, s1, s2", False, 14),
        ("vsqrt.f32", "s0, s1", False, 14),
        ("vmov", "r0, r1, d0", False, 2),
        ("vmov", "s0, r1", False, 1),
        ("bne.n", "80001c0", False, 1),
        ("tbb", "[pc, r3]", False, 2),
        ("sdiv", "r0, r1, r2", False, 7),
    ],
)
def test_each_class_costs_what_the_table_says(mnemonic, operands, after_load_store, cycles):
    assert instruction_cycles(insn(mnemonic, operands), after_load_store) == cycles


def test_an_unknown_instruction_is_an_error_naming_it_and_where() -> None:
    with pytest.raises(ValueError, match="unknown instruction 'wfi' at 0x100 in main"):
        instruction_cycles(insn("wfi", "", "main"), False)


def test_double_precision_is_recognised() -> None:
    assert insn("vmul.f64", "d7, d7, d7").double_precision
    assert insn("vadd", "d0, d1, d2").double_precision
    assert not insn("vadd.f32", "s0, s1, s2").double_precision
    assert not insn("vpush", "{d8-d9}").double_precision
