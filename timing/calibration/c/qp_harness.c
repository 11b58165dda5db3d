/* The MPC task on the emulated board: per recorded step, the QP's linear cost q from the
 * step's parameters (the MPC's state, last input, reference and disturbance), then OSQP's
 * update and solve, each a counted region; after the steps, numeric refactorisations
 * (osqp_update_rho) as regions of their own. The QP is the project's, set up on the host and
 * written by OSQP's code generation (qp_workspace.c, embedded mode 2, single precision);
 * qp_points.h holds the gradient map and the parameters of each step (written by
 * quadcosim.timing.calibration). Part of quadcosim (docs/timing.md, "Calibration").
 *
 * Output, one line per region:  gradient K | solve K ITER RHO_UPDATES STATUS U0 U1 U2 U3 |
 * factorisation J STATUS   (U: the first input's floats as IEEE bits).
 */
#include "calib.h"
#include "osqp.h"
#include "qp_points.h"
#include "qp_workspace.h"

static OSQPFloat gradient[QP_VARIABLES];

static void linear_cost(const float *parameters) {
    for (int i = 0; i < QP_VARIABLES; ++i) {
        const float *row = &qp_gradient_map[i * QP_PARAMETERS];
        float sum = qp_gradient_constant[i];
        for (int j = 0; j < QP_PARAMETERS; ++j) {
            sum += row[j] * parameters[j];
        }
        gradient[i] = sum;
    }
}

static void print_line_end(void) { calib_print("\n"); }

int main(void) {
    OSQPInt status = 0;
    for (int k = 0; k < QP_STEPS; ++k) {
        calib_begin();
        linear_cost(&qp_parameters[k * QP_PARAMETERS]);
        calib_end();
        calib_print("gradient ");
        calib_print_int(k);
        print_line_end();

        calib_begin();
        status = osqp_update_data_vec(&qp_solver, gradient, OSQP_NULL, OSQP_NULL);
        if (!status) {
            status = osqp_solve(&qp_solver);
        }
        calib_end();
        calib_print("solve ");
        calib_print_int(k);
        calib_print(" ");
        calib_print_int((int32_t)qp_solver.info->iter);
        calib_print(" ");
        calib_print_int((int32_t)qp_solver.info->rho_updates);
        calib_print(" ");
        calib_print_int(status ? -(int32_t)status : (int32_t)qp_solver.info->status_val);
        for (int i = 0; i < QP_INPUTS; ++i) {
            calib_print(" ");
            calib_print_float_bits(qp_solver.solution->x[i]);
        }
        print_line_end();
    }
    for (int j = 0; j < QP_FACTORISATIONS; ++j) {
        calib_begin();
        status = osqp_update_rho(&qp_solver, qp_factorisation_rho[j]);
        calib_end();
        calib_print("factorisation ");
        calib_print_int(j);
        calib_print(" ");
        calib_print_int((int32_t)status);
        print_line_end();
    }
    return 0;
}
