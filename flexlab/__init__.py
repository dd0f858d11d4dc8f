"""flexlab: a Jupyter course pack for the flexible-shaft lab (ETH experiment 3.7A).

The core (constants, model, results file) imports neither matplotlib nor
ipywidgets; :mod:`flexlab.plots`, :mod:`flexlab.widgets` and the course's
:func:`check` (:mod:`flexlab.course`) are imported on first use of one of their
names, so ``import flexlab`` stays fast in scripts and tests.
"""

from importlib import import_module

from .params import J_INCREASED, J_NOMINAL, LabParams, ShaftParams
from .model import (
    antiresonance_frequency,
    asymptotic_slope,
    clean_transfer_function,
    magnitude_slope,
    notch_frequency,
    peak_frequency,
    poles,
    relative_degree,
    resonance_frequency,
    state_space,
    transfer_functions,
    zeros,
)
from .formatting import format_complex, format_fixed, format_number, format_roots
from .results import DEFAULT_RESULTS_FILE, get_result, load_results, save_results, summarise
from .recording import Recording
from .profiles import PROFILES, closed_loop_disturbance, disturbance_steps, input_steps, profile, reference_steps
from .plant import LinearPlant, Plant, VirtualLab
from .experiment import plateaus, record_profile, run_closed_loop, run_open_loop, step_characteristics
from .goertzel import goertzel
from .pi import (PI, DesignSpec, DiscretePI, check_design, closed_loop_recording, design_pi, loop_margins,
                 simulate_pi_loop)
from .frequency import (DEFAULT_OMEGAS, FrequencyResponse, measure_disturbance_response, measure_frequency_response,
                        settling_time, snap_frequency, sweep_frequencies)

__version__ = "0.1.0"

# name -> module, for the layers that pull in matplotlib or ipywidgets
_LAZY = {
    "bode_diagram": "plots",
    "pole_zero_map": "plots",
    "mark_resonances": "plots",
    "mark_margins": "plots",
    "loop_diagram": "plots",
    "plot_recordings": "plots",
    "plot_frequency_responses": "plots",
    "InertiaExplorer": "widgets",
    "PITuner": "widgets",
    "FeedbackForm": "widgets",
    "check": "course.answers",
}

__all__ = [
    "ShaftParams",
    "LabParams",
    "J_NOMINAL",
    "J_INCREASED",
    "state_space",
    "transfer_functions",
    "clean_transfer_function",
    "poles",
    "zeros",
    "relative_degree",
    "magnitude_slope",
    "asymptotic_slope",
    "antiresonance_frequency",
    "notch_frequency",
    "peak_frequency",
    "resonance_frequency",
    "format_number",
    "format_fixed",
    "format_complex",
    "format_roots",
    "DEFAULT_RESULTS_FILE",
    "save_results",
    "load_results",
    "get_result",
    "summarise",
    "check",
    "Recording",
    "PROFILES",
    "profile",
    "input_steps",
    "disturbance_steps",
    "reference_steps",
    "closed_loop_disturbance",
    "Plant",
    "LinearPlant",
    "VirtualLab",
    "run_open_loop",
    "run_closed_loop",
    "plateaus",
    "record_profile",
    "step_characteristics",
    "goertzel",
    "DEFAULT_OMEGAS",
    "FrequencyResponse",
    "measure_frequency_response",
    "measure_disturbance_response",
    "settling_time",
    "snap_frequency",
    "sweep_frequencies",
    "PI",
    "DiscretePI",
    "DesignSpec",
    "check_design",
    "design_pi",
    "loop_margins",
    "simulate_pi_loop",
    "closed_loop_recording",
    *_LAZY,
]


def __getattr__(name):
    if name in _LAZY:
        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'flexlab' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
