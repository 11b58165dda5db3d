"""A foreign plant for the tests: quadrotor_physics exported as FMI 2.0 Co-Simulation by PythonFMU
(`pythonfmu build -f ForeignQuad2.py quadrotor_physics.py`)."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from quadrotor_physics import INPUTS, OUTPUTS, PARAMETERS, QuadrotorPhysics


class ForeignQuad2(Fmi2Slave):
    author = "quadcosim tests"
    description = "quadrotor rigid body, motor lag, RK4; its own variable names"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.physics = QuadrotorPhysics()
        for names, causality, variability in (
            (tuple(PARAMETERS), Fmi2Causality.parameter, Fmi2Variability.fixed),
            (INPUTS, Fmi2Causality.input, Fmi2Variability.continuous),
            (OUTPUTS, Fmi2Causality.output, Fmi2Variability.continuous),
        ):
            for name in names:
                self.register_variable(
                    Real(
                        name,
                        causality=causality,
                        variability=variability,
                        getter=self._getter(name),
                        setter=self._setter(name),
                    ),
                    nested=False,
                )

    def _getter(self, name):
        return lambda: self.physics.values[name]

    def _setter(self, name):
        def set_value(value):
            self.physics.values[name] = value

        return set_value

    def exit_initialization_mode(self):
        self.physics.initialize()

    def do_step(self, current_time, step_size):
        self.physics.step(step_size)
        return True
