"""A foreign plant for the tests: quadrotor_physics exported as FMI 3.0 Co-Simulation by PythonFMU3
(`pythonfmu3 build -f ForeignQuad3.py quadrotor_physics.py`)."""

from pythonfmu3 import Float64, Fmi3Causality, Fmi3Slave, Fmi3Variability
from quadrotor_physics import INPUTS, OUTPUTS, PARAMETERS, QuadrotorPhysics


class ForeignQuad3(Fmi3Slave):
    author = "quadcosim tests"
    description = "quadrotor rigid body, motor lag, RK4; its own variable names"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.physics = QuadrotorPhysics()
        self.time = 0.0
        self.register_variable(
            Float64(
                "time", causality=Fmi3Causality.independent, variability=Fmi3Variability.continuous
            )
        )
        for names, causality, variability in (
            (tuple(PARAMETERS), Fmi3Causality.parameter, Fmi3Variability.fixed),
            (INPUTS, Fmi3Causality.input, Fmi3Variability.continuous),
            (OUTPUTS, Fmi3Causality.output, Fmi3Variability.continuous),
        ):
            for name in names:
                self.register_variable(
                    Float64(
                        name,
                        causality=causality,
                        variability=variability,
                        start=None
                        if causality == Fmi3Causality.output
                        else self.physics.values[name],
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
        self.time = current_time + step_size
        return True
