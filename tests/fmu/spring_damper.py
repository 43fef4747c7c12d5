"""A mass-spring-damper as an FMI 2.0 co-simulation FMU, built with pythonfmu.

    m x'' + c x' + k x = force

Input ``force`` (N); outputs ``x`` (m) and ``v`` (m/s). Parameters: ``mass_kg``,
``stiffness_n_per_m``, ``damping_ns_per_m`` and the initial position ``x0_m``
(the mass starts at rest). Each ``fmi2DoStep(t, h)`` takes one classic
fourth-order Runge-Kutta step of size h with the force held constant over it.

Fault injection, for testing how a co-simulation master copes. Each of these
parameters is off when negative (the default, -1); otherwise the fault fires
in the first ``fmi2DoStep`` whose start time t reaches it (t >= value, to
1e-9 s):

- ``fail_at_s``: ``do_step`` raises an exception. pythonfmu turns an
  exception into ``fmi2Fatal`` (it logs "Fatal py exception encountered:
  [doStep] ..." through the FMU logger first). Returning ``False`` from
  ``do_step`` would only give ``fmi2Discard``, which is not a failure of the
  step. After ``fmi2Fatal``, FMI 2.0 allows no further call on the
  instance, not even ``fmi2FreeInstance``.
- ``hang_at_s``: ``do_step`` sleeps forever (a hung plant).
- ``crash_at_s``: ``do_step`` sends SIGKILL to its own process (a crashed
  plant). A pythonfmu model runs inside the importing process, so that is the
  importer: the fmpy worker, or whatever else loaded the FMU.

It also prints one line to stdout when it leaves initialization mode, as
FMUs do: a host that uses stdout for its own protocol must keep it apart.

Build it with tests/python/build_test_fmus.py.
"""

import os
import signal
import time

from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

# How close a step's start time must come to a fault time to trigger it.
FAULT_TIME_TOLERANCE_S = 1e-9


def _reached(t: float, at: float) -> bool:
    """Whether the fault time ``at`` (off when negative) is reached at time t."""
    return at >= 0.0 and t >= at - FAULT_TIME_TOLERANCE_S


# pythonfmu finds the model class with a regular expression that needs the
# literal form `class Name(Fmi2Slave):` on one line.
class SpringDamper(Fmi2Slave):
    """Mass-spring-damper driven by a force; see the module docstring."""

    author = "settle"
    description = "Mass-spring-damper driven by a force input, classic RK4 per step"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.force = 0.0
        self.x = 0.0
        self.v = 0.0
        self.mass_kg = 1.0
        self.stiffness_n_per_m = 100.0
        self.damping_ns_per_m = 2.0
        self.x0_m = 0.0
        self.fail_at_s = -1.0
        self.hang_at_s = -1.0
        self.crash_at_s = -1.0

        self.register_variable(
            Real("force", causality=Fmi2Causality.input,
                 variability=Fmi2Variability.continuous,
                 description="Force on the mass [N]"))
        self.register_variable(
            Real("x", causality=Fmi2Causality.output,
                 variability=Fmi2Variability.continuous,
                 description="Position of the mass [m]"))
        self.register_variable(
            Real("v", causality=Fmi2Causality.output,
                 variability=Fmi2Variability.continuous,
                 description="Velocity of the mass [m/s]"))
        for name, description in [
            ("mass_kg", "Mass [kg]"),
            ("stiffness_n_per_m", "Spring stiffness [N/m]"),
            ("damping_ns_per_m", "Damping coefficient [N s/m]"),
            ("x0_m", "Initial position [m]"),
            ("fail_at_s", "Raise in do_step from this time on (fmi2Fatal) [s]; off if < 0"),
            ("hang_at_s", "Sleep forever in do_step from this time on [s]; off if < 0"),
            ("crash_at_s", "SIGKILL the own process in do_step from this time on [s]; off if < 0"),
        ]:
            self.register_variable(
                Real(name, causality=Fmi2Causality.parameter,
                     variability=Fmi2Variability.fixed, description=description))

    def to_xml(self, model_options=None) -> Element:
        """pythonfmu's model description plus the ModelStructure/InitialUnknowns
        that FMI 2.0 requires for outputs with initial="calculated" (pythonfmu
        writes only the Outputs): x depends on x0_m, v on nothing."""
        root = super().to_xml(model_options or {})
        index = {v.name: i + 1 for i, v in enumerate(self.vars.values())}
        unknowns = SubElement(root.find("ModelStructure"), "InitialUnknowns")
        for name, dependencies in [("x", ["x0_m"]), ("v", [])]:
            SubElement(unknowns, "Unknown", index=str(index[name]),
                       dependencies=" ".join(str(index[d]) for d in dependencies))
        return root

    def exit_initialization_mode(self):
        self.x = self.x0_m
        self.v = 0.0
        print(f"SpringDamper {self.instance_name}: initialized, x0 = {self.x0_m} m")

    def do_step(self, current_time: float, step_size: float) -> bool:
        self._inject_faults(current_time)
        self.x, self.v = self._rk4(self.x, self.v, step_size)
        return True

    def _inject_faults(self, t: float) -> None:
        if _reached(t, self.crash_at_s):
            os.kill(os.getpid(), signal.SIGKILL)
        if _reached(t, self.hang_at_s):
            while True:
                time.sleep(3600.0)
        if _reached(t, self.fail_at_s):
            raise RuntimeError(f"SpringDamper: injected failure at t = {t} s (fail_at_s = {self.fail_at_s})")

    def _acceleration(self, x: float, v: float) -> float:
        return (self.force - self.damping_ns_per_m * v - self.stiffness_n_per_m * x) / self.mass_kg

    def _rk4(self, x: float, v: float, h: float):
        """One classic Runge-Kutta step of the state (x, v) over h."""
        k1x, k1v = v, self._acceleration(x, v)
        k2x, k2v = v + 0.5 * h * k1v, self._acceleration(x + 0.5 * h * k1x, v + 0.5 * h * k1v)
        k3x, k3v = v + 0.5 * h * k2v, self._acceleration(x + 0.5 * h * k2x, v + 0.5 * h * k2v)
        k4x, k4v = v + h * k3v, self._acceleration(x + h * k3x, v + h * k3v)
        return (x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x),
                v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v))
