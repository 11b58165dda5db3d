/* The MPC task on DAQP on the emulated board: the project's condensed QP (its dense Hessian,
 * constraint matrix and bounds from the host) set up once by DAQP (not counted: on a flight
 * computer it is done before the flight), then per recorded step the QP's linear cost q from
 * the step's parameters and DAQP's update of v and solve (one counted region), warm-started
 * from the working set of the step before, as the flown daqp.Model does. DAQP's C sources
 * (its sdist, DAQP_SINGLE_PRECISION) allocate at setup only: a bump allocator serves them.
 * daqp_points.h (written by quadcosim.timing.calibration) holds the QP and the parameters.
 * Part of quadcosim (docs/timing.md, "DAQP: the second QP solver").
 *
 * Output, one line per region:  solve K ITER EXITFLAG U0 U1 U2 U3  (U: IEEE bits).
 */
#include <stddef.h>
#include <string.h>

#include "api.h"
#include "calib.h"
#include "daqp_points.h"

#define ARENA_BYTES (96 * 1024)
static unsigned char arena[ARENA_BYTES] __attribute__((aligned(8)));
static size_t arena_used;

void *malloc(size_t size) {
    size_t start = (arena_used + 7u) & ~(size_t)7u;
    if (start + size > ARENA_BYTES) {
        calib_print("out of memory\n");
        calib_exit(3);
    }
    arena_used = start + size;
    return &arena[start];
}

void *calloc(size_t count, size_t size) {
    void *block = malloc(count * size);
    memset(block, 0, count * size);
    return block;
}

void *realloc(void *block, size_t size) {
    void *moved = malloc(size);
    if (block != NULL) {
        memcpy(moved, block, size); /* the arena is contiguous: the old block fits */
    }
    return moved;
}

void free(void *block) { (void)block; }

static c_float hessian[DQ_VARIABLES * DQ_VARIABLES];
static c_float constraint[DQ_CONSTRAINTS * DQ_VARIABLES];
static c_float upper[DQ_CONSTRAINTS], lower[DQ_CONSTRAINTS];
static c_float gradient[DQ_VARIABLES];
static c_float solution[DQ_VARIABLES];
static int sense[DQ_CONSTRAINTS];

static void linear_cost(const float *parameters) {
    for (int i = 0; i < DQ_VARIABLES; ++i) {
        const float *row = &qp_gradient_map[i * QP_PARAMETERS];
        float sum = qp_gradient_constant[i];
        for (int j = 0; j < QP_PARAMETERS; ++j) {
            sum += row[j] * parameters[j];
        }
        gradient[i] = sum;
    }
}

int main(void) {
    memcpy(hessian, dq_hessian, sizeof(dq_hessian));
    memcpy(constraint, dq_constraint, sizeof(dq_constraint));
    memcpy(upper, dq_upper, sizeof(dq_upper));
    memcpy(lower, dq_lower, sizeof(dq_lower));
    linear_cost(&qp_parameters[0]);
    DAQPProblem qp = {DQ_VARIABLES, DQ_CONSTRAINTS, 0,    hessian, gradient, constraint,
                      upper,        lower,          sense, NULL,   0,        0};
    DAQPWorkspace work = {0};
    if (setup_daqp(&qp, &work, NULL) < 0) {
        calib_print("setup failed\n");
        calib_exit(2);
    }
    DAQPResult result = {solution, NULL, 0, 0, 0, 0, 0, 0, 0};
    for (int k = 0; k < QP_STEPS; ++k) {
        linear_cost(&qp_parameters[k * QP_PARAMETERS]);
        calib_begin();
        daqp_update_ldp(DAQP_UPDATE_v, &work, &qp);
        daqp_solve(&result, &work);
        calib_end();
        calib_print("solve ");
        calib_print_int(k);
        calib_print(" ");
        calib_print_int((int32_t)result.iter);
        calib_print(" ");
        calib_print_int((int32_t)result.exitflag);
        for (int i = 0; i < QP_INPUTS; ++i) {
            calib_print(" ");
            calib_print_float_bits(solution[i]);
        }
        calib_print("\n");
    }
    return 0;
}
