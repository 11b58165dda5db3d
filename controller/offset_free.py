"""The offset-free MPC channel: the MPC's model augmented with a constant disturbance, its
observer, and the target calculation that makes each plan cancel the estimate.

Each step (docs/controllers.md, "Offset-free MPC"):
1. observe: the disturbance observer (disturbance_observer.py) updates d from the measured
   state and the input U1..U4 applied over the step before, and turns it into the linear
   model's disturbance d_m whose equilibrium is the plant's (model_disturbance);
2. plan: the reference states are shifted to the model's steady state under d_m
   (x_ref + T_x d_m: the tilt that cancels a horizontal force, ...), and the QP, the same size
   as the plain MPC's, predicts with d_m held over the horizon (X gains D d_m);
3. applied: the controller tells the channel the U1..U4 it sent to the mixer (the plan's first
   input; the cascade's thrust and attitude-loop torques; the parallel controller's blend),
   which the next update measures with;
4. between solves (parallel controller) retarget moves a replayed input with the estimate.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from quadcosim.contract import ReferencePreview, VehicleState
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.disturbance_observer import (
    DisturbanceObserver,
    disturbance_input,
    model_disturbance,
    observer_eigenvalues,
    steady_state_target,
)
from quadcosim.controller.linear_model import reference_states, state_vector
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.mpc import LinearMpc, MpcModel, MpcPlan, capped_solve
from quadcosim.timing.work import KernelWork


class OffsetFreeChannel:
    """An offset-free MPC as a channel, with MpcChannel's interface (plan, note_applied, reset,
    last_input) plus observe (every step, before plan) and applied (every step, after it).

    model: the plain prediction model (mpc_models.full_model or cascade_model); the channel
    adds the disturbance input. The observer measures with the U1..U4 the mixer lets through,
    so a saturated step is not taken for a disturbance.
    """

    def __init__(self, config: ControllerConfig, model: MpcModel) -> None:
        self.config = config
        augmented = dataclasses.replace(model, disturbance=disturbance_input(config))
        self.mpc = LinearMpc(augmented, config.mpc)
        self.observer = DisturbanceObserver(config, observer_eigenvalues(config))
        self.target_state, self.target_input = steady_state_target(augmented)
        self.mixer = Mixer(config.vehicle)
        fits = KernelWork(observer_update=1, mixer=1)
        self.step_kernels = (fits, fits + KernelWork(mixer_saturations=1))
        """The fixed-cost work of every step: the observer's update and target, and the mixer
        that `applied` passes the step's input through, when it fits the rotors and when it
        saturates them."""
        self.reset()

    def reset(self) -> None:
        self.mpc.reset()
        self.observer.reset()
        self.last_input = self.mpc.equilibrium_input.copy()
        self.model_estimate = np.zeros(self.target_state.shape[1])
        """The linear model's disturbance d_m of this step (model_disturbance)."""
        self.planned_estimate = self.model_estimate

    def retune(self, config: ControllerConfig, model: MpcModel) -> None:
        """New weights or observer time constant in flight (controller/retune.py): `model` is
        the plain model built from `config`; the QP, the target and the observer's eigenvalues
        follow, the estimate is kept."""
        self.config = config
        augmented = dataclasses.replace(model, disturbance=disturbance_input(config))
        self.mpc.retune(augmented)
        self.target_state, self.target_input = steady_state_target(augmented)
        self.observer.set_eigenvalues(observer_eigenvalues(config))

    @property
    def estimate(self) -> np.ndarray:
        """The disturbance estimate d (disturbance_observer.DISTURBANCE_NAMES) of this step."""
        return self.observer.estimate

    def observe(self, state: VehicleState) -> None:
        """Measure this step's state: the observer's update (once per step, before plan)."""
        estimate = self.observer.update(state)
        self.model_estimate = model_disturbance(estimate, self.config.vehicle.gravity_m_s2)

    def plan(
        self,
        t_s: float,
        state: VehicleState,
        reference: ReferencePreview,
        max_iter: int | None = None,
    ) -> MpcPlan:
        """Solve the QP for this step, with the disturbance estimate of this step's `observe`
        in the prediction and in the target (increments relative to the channel's last input;
        max_iter: LinearMpc.solve's cap). `planned_estimate` keeps that estimate, which
        `retarget` moves a replayed input from."""
        config = self.config
        ref = reference_states(reference, config.vehicle.gravity_m_s2, config.control_period_s)
        estimate = self.model_estimate
        ref += self.target_state @ estimate
        plan = capped_solve(
            self.mpc, max_iter, state_vector(state), self.last_input, ref, t_s, estimate
        )
        self.last_input = plan.inputs[0]
        self.planned_estimate = estimate
        return plan

    @property
    def mixer_saturated(self) -> bool:
        """Whether `applied` saturated the mixer this step."""
        return self.mixer.last_saturated

    def retarget(self, inputs: np.ndarray) -> np.ndarray:
        """A stored plan's input (m,) moved by the change of the steady-state input since that
        plan was solved: U + T_u (d_m,now - d_m,solve) (what the parallel controller replays)."""
        return inputs + self.target_input @ (self.model_estimate - self.planned_estimate)

    def note_applied(self, inputs: np.ndarray) -> None:
        """This step's channel output came from a stored plan (the next first increment is taken
        from it)."""
        self.last_input = inputs

    def applied(self, inputs: np.ndarray) -> None:
        """This step's U1..U4 (4,) as the channel's controller sent them; the observer takes
        what the mixer lets through of them."""
        mixer = self.mixer
        self.observer.applied(mixer.thrust_torque(mixer.rotor_thrusts(inputs)))
