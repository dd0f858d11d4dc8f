"""flexlab: a Jupyter course pack for the flexible-shaft lab (ETH experiment 3.7A).

Every public name is imported from its module on first use (PEP 562), so
``import flexlab`` costs nothing and a command or a script pays only for what it
uses: ``from flexlab import ShaftParams`` does not load python-control, and no
name below :mod:`flexlab.plots` loads matplotlib. The modules, by layer:

* ``params``, ``recording``, ``profiles``, ``goertzel``, ``formatting``;
* ``model`` (state space, transfer functions, features), ``results``;
* ``plant`` (the simulator and the virtual rig), ``experiment`` (runners);
* ``frequency`` (the sweep), ``multisine`` (every frequency at once), ``pi`` (the controller and its design check);
* ``identification`` (fits of the rig's constants), ``validation`` (tests of a fit on fresh data);
* ``plots``, ``widgets``; the course half in :mod:`flexlab.course`.
"""

from importlib import import_module

# the one name that is also a module's: importing flexlab.goertzel (as flexlab.frequency does) would bind the
# module to flexlab.goertzel, so the function is bound first (the module needs only numpy)
from .goertzel import goertzel

__version__ = "0.1.0"

#: public name -> the module that defines it
_NAMES = {
    "params": ("ShaftParams", "LabParams", "J_NOMINAL", "J_INCREASED"),
    "model": ("state_space", "transfer_functions", "clean_transfer_function", "poles", "zeros", "relative_degree",
              "magnitude_slope", "asymptotic_slope", "antiresonance_frequency", "resonance_frequency",
              "notch_frequency", "peak_frequency"),
    "formatting": ("format_number", "format_fixed", "format_complex", "format_roots"),
    "results": ("DEFAULT_RESULTS_FILE", "save_results", "load_results", "get_result", "summarise"),
    "course.verdicts.answers": ("check",),
    "course.verdicts.roots": ("same_roots",),
    "course.verdicts.transfer_functions": ("same_response",),
    "recording": ("Recording",),
    "profiles": ("PROFILES", "profile", "input_steps", "disturbance_steps", "reference_steps",
                 "closed_loop_disturbance"),
    "plant": ("Plant", "LinearPlant", "VirtualLab"),
    "experiment": ("run_open_loop", "run_closed_loop", "plateaus", "record_profile", "step_characteristics"),
    "frequency": ("DEFAULT_OMEGAS", "FrequencyResponse", "measure_frequency_response", "measure_disturbance_response",
                  "settling_time", "snap_frequency", "sweep_frequencies"),
    "pi": ("PI", "DiscretePI", "DesignSpec", "check_design", "check_on_rig", "design_pi", "loop_margins",
           "simulate_pi_loop", "closed_loop_recording"),
    "plots": ("bode_diagram", "pole_zero_map", "mark_resonances", "mark_margins", "loop_diagram", "plot_recordings",
              "plot_frequency_responses"),
    "widgets": ("InertiaExplorer", "PITuner", "FeedbackForm"),
}
_MODULE_OF = {name: module for module, names in _NAMES.items() for name in names}

__all__ = [name for names in _NAMES.values() for name in names] + ["goertzel"]


def __getattr__(name):
    if name in _MODULE_OF:
        value = getattr(import_module(f".{_MODULE_OF[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'flexlab' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_MODULE_OF))
