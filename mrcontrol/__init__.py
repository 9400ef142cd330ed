"""mrcontrol: design and score controllers of MR semi-active suspensions and engine mounts.

The public API is re-exported here explicitly; see the README for a tour.
"""

from .bound import BoundSolution, solve_bound
from .closedloop import ClosedLoop, Response
from .controllers import REGISTRY as CONTROLLERS
from .controllers import BuildContext, ControlLaw, Controller
from .dampers import Damper, inverse_model, load_damper, steady_cycle
from .designs import Study, load_study
from .errors import UserError
from .frequency import gain_benchmark
from .indices import comfort, index_ratios, signal_indices
from .params import ParameterError
from .roads import RoadProfile, read_csv, road_from_section, write_csv
from .vehicles import FlexibleBody, Mode, Vehicle, VehicleParameters, load_vehicle, modes

__version__ = "0.1.0"

__all__ = [
    "CONTROLLERS",
    "BoundSolution",
    "BuildContext",
    "ClosedLoop",
    "ControlLaw",
    "Controller",
    "Damper",
    "FlexibleBody",
    "Mode",
    "ParameterError",
    "Response",
    "RoadProfile",
    "Study",
    "UserError",
    "Vehicle",
    "VehicleParameters",
    "comfort",
    "gain_benchmark",
    "index_ratios",
    "inverse_model",
    "load_damper",
    "load_study",
    "load_vehicle",
    "modes",
    "read_csv",
    "road_from_section",
    "signal_indices",
    "solve_bound",
    "steady_cycle",
    "write_csv",
]
