/* QEMU TCG plugin: exact counts of the guest instructions executed between two markers.
 *
 * Arguments: text=START:END (hex, the guest code range counted), begin=ADDR, end=ADDR (the
 * first instructions of the harness's calib_begin and calib_end), out=FILE.
 * Every instruction in the range gets an inline counter; every translation block a callback
 * that notes where control came from, so each instruction that ended a block and was not
 * followed by the next address counts as taken (a branch that jumped). At calib_begin the
 * counters are copied; at calib_end each instruction whose counts changed is written as
 *     ADDRESS EXECUTED TAKEN          (hex address, decimal counts)
 * between "region N" and "end" lines. One vCPU, no interrupts in the harness: exact and
 * repeatable. Part of quadcosim (docs/timing.md, "Calibration").
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qemu_plugin_abi.h"

QEMU_PLUGIN_EXPORT int qemu_plugin_version = 1;

typedef struct {
    uint64_t start, end, begin, finish;
    size_t slots;
    uint64_t *executed, *taken, *executed_at_begin, *taken_at_begin;
    uint64_t previous_end;   /* the address after the last instruction of the previous block */
    int64_t previous_last;   /* its last instruction's slot, -1 outside the range */
    int counting;
    unsigned regions;
    FILE *out;
} Counter;

typedef struct {
    uint64_t first;
    uint64_t after_last;
    int64_t last;
} Block;

static Counter counter;

static int64_t slot_of(uint64_t address) {
    if (address < counter.start || address >= counter.end) {
        return -1;
    }
    return (int64_t)((address - counter.start) / 2);
}

static void on_block(unsigned int vcpu, void *data) {
    const Block *block = data;
    (void)vcpu;
    if (counter.previous_last >= 0 && counter.previous_end != block->first) {
        counter.taken[counter.previous_last] += 1;
    }
    counter.previous_end = block->after_last;
    counter.previous_last = block->last;
}

static void on_begin(unsigned int vcpu, void *data) {
    (void)vcpu;
    (void)data;
    size_t bytes = counter.slots * sizeof(uint64_t);
    memcpy(counter.executed_at_begin, counter.executed, bytes);
    memcpy(counter.taken_at_begin, counter.taken, bytes);
    counter.counting = 1;
}

static void on_end(unsigned int vcpu, void *data) {
    (void)vcpu;
    (void)data;
    if (!counter.counting) {
        return;
    }
    counter.counting = 0;
    fprintf(counter.out, "region %u\n", counter.regions++);
    for (size_t i = 0; i < counter.slots; ++i) {
        uint64_t executed = counter.executed[i] - counter.executed_at_begin[i];
        uint64_t taken = counter.taken[i] - counter.taken_at_begin[i];
        if (executed || taken) {
            fprintf(counter.out, "%llx %llu %llu\n", (unsigned long long)(counter.start + 2 * i),
                    (unsigned long long)executed, (unsigned long long)taken);
        }
    }
    fputs("end\n", counter.out);
}

static void on_translate(qemu_plugin_id_t id, struct qemu_plugin_tb *tb) {
    (void)id;
    size_t n = qemu_plugin_tb_n_insns(tb);
    Block *block = calloc(1, sizeof(Block)); /* lives as long as the translation: never freed */
    struct qemu_plugin_insn *last = qemu_plugin_tb_get_insn(tb, n - 1);
    block->first = qemu_plugin_tb_vaddr(tb);
    block->after_last = qemu_plugin_insn_vaddr(last) + qemu_plugin_insn_size(last);
    block->last = slot_of(qemu_plugin_insn_vaddr(last));
    qemu_plugin_register_vcpu_tb_exec_cb(tb, on_block, QEMU_PLUGIN_CB_NO_REGS, block);
    for (size_t i = 0; i < n; ++i) {
        struct qemu_plugin_insn *insn = qemu_plugin_tb_get_insn(tb, i);
        uint64_t address = qemu_plugin_insn_vaddr(insn);
        if (address == counter.begin) {
            qemu_plugin_register_vcpu_insn_exec_cb(insn, on_begin, QEMU_PLUGIN_CB_NO_REGS, NULL);
        }
        if (address == counter.finish) {
            qemu_plugin_register_vcpu_insn_exec_cb(insn, on_end, QEMU_PLUGIN_CB_NO_REGS, NULL);
        }
        int64_t slot = slot_of(address);
        if (slot >= 0) {
            qemu_plugin_register_vcpu_insn_exec_inline(insn, QEMU_PLUGIN_INLINE_ADD_U64,
                                                       &counter.executed[slot], 1);
        }
    }
}

static void on_quit(qemu_plugin_id_t id, void *data) {
    (void)id;
    (void)data;
    fprintf(counter.out, "regions %u\n", counter.regions);
    fclose(counter.out);
}

static int parse_argument(const char *argument, const char **out_path) {
    unsigned long long a, b;
    if (sscanf(argument, "text=%llx:%llx", &a, &b) == 2) {
        counter.start = a & ~1ULL;
        counter.end = b;
    } else if (sscanf(argument, "begin=%llx", &a) == 1) {
        counter.begin = a & ~1ULL; /* a Thumb function's symbol has bit 0 set */
    } else if (sscanf(argument, "end=%llx", &a) == 1) {
        counter.finish = a & ~1ULL;
    } else if (strncmp(argument, "out=", 4) == 0) {
        *out_path = argument + 4;
    } else {
        fprintf(stderr, "insn_count_plugin: unknown argument '%s'\n", argument);
        return 1;
    }
    return 0;
}

QEMU_PLUGIN_EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info,
                                           int argc, char **argv) {
    const char *out_path = NULL;
    (void)info;
    for (int i = 0; i < argc; ++i) {
        if (parse_argument(argv[i], &out_path)) {
            return 1;
        }
    }
    if (!out_path || counter.end <= counter.start || !counter.begin || !counter.finish) {
        fprintf(stderr, "insn_count_plugin: needs text=START:END, begin=, end= and out=\n");
        return 1;
    }
    counter.slots = (size_t)((counter.end - counter.start + 1) / 2);
    counter.executed = calloc(counter.slots, sizeof(uint64_t));
    counter.taken = calloc(counter.slots, sizeof(uint64_t));
    counter.executed_at_begin = calloc(counter.slots, sizeof(uint64_t));
    counter.taken_at_begin = calloc(counter.slots, sizeof(uint64_t));
    counter.previous_last = -1;
    counter.out = fopen(out_path, "w");
    if (!counter.executed || !counter.taken || !counter.executed_at_begin ||
        !counter.taken_at_begin || !counter.out) {
        fprintf(stderr, "insn_count_plugin: cannot allocate counters or open %s\n", out_path);
        return 1;
    }
    qemu_plugin_register_vcpu_tb_trans_cb(id, on_translate);
    qemu_plugin_register_atexit_cb(id, on_quit, NULL);
    return 0;
}
