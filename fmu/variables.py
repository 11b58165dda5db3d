"""Value references of an FMU, read from its modelDescription.xml (never duplicated by hand)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path


@dataclass(frozen=True)
class FmuVariables:
    """Name -> value reference maps by causality, the GUID, the FMI version and the identifier."""

    guid: str
    """FMI 2.0 guid, or FMI 3.0 instantiationToken."""
    inputs: dict[str, int]
    parameters: dict[str, int]
    outputs: dict[str, int]
    fmi_version: str = "2.0"
    """The model description's fmiVersion: "2.0" or "3.0" (or another, which no Plant drives)."""
    model_identifier: str | None = None
    """The Co-Simulation interface's modelIdentifier (the shared library's name); None when the
    FMU has no Co-Simulation interface."""
    aliases: dict[str, str] = field(default_factory=dict)
    """Plant-interface name -> the FMU's own name (`[plant.variables]`, fmu/interface.py);
    reference() looks a name up through it. Empty for the FMU's own names."""

    @property
    def all(self) -> dict[str, int]:
        return {**self.inputs, **self.parameters, **self.outputs}

    def reference(self, name: str) -> int:
        """Value reference of a variable; KeyError naming it and listing the known ones."""
        try:
            return self.all[self.aliases.get(name, name)]
        except KeyError:
            raise KeyError(
                f"the FMU has no variable {name!r}; known: {', '.join(self.all)}"
            ) from None


@lru_cache(maxsize=8)
def read_variables(fmu_or_xml: Path) -> FmuVariables:
    """Float64 (FMI 2.0: Real) variables of an .fmu file (or of a bare modelDescription.xml); a
    foreign FMU is checked against the plant interface (fmu/interface.py), not by fmpy's
    validation."""
    from fmpy import read_model_description  # here: importing this module needs no fmpy

    description = read_model_description(str(fmu_or_xml), validate=False)
    groups: dict[str, dict[str, int]] = {"input": {}, "parameter": {}, "output": {}}
    for variable in description.modelVariables:
        if variable.causality in groups and variable.type in ("Real", "Float64"):
            groups[variable.causality][variable.name] = variable.valueReference
    co_simulation = description.coSimulation
    return FmuVariables(
        description.guid,
        groups["input"],
        groups["parameter"],
        groups["output"],
        fmi_version=description.fmiVersion,
        model_identifier=co_simulation.modelIdentifier if co_simulation is not None else None,
    )
