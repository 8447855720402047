"""rotortrain.common: the element and topology description both back-ends read."""
from .elements import BladeSegment, Disk, Gear, Model, RigidBlade, Rotor, Shaft
from .edit import replace_element
from .serialize import model_to_dict
from .parameters import get_parameter, parameter_keys, with_parameters
from .errors import ModelError, RotortrainError
from .results import ModalResult, Mode
from .schema import from_dict, load_file, loads, loads_json
from .topology import KinematicGroup, Spring, kinematic_groups, rigid_body_shape, springs

__all__ = ["BladeSegment", "Disk", "Gear", "Model", "RigidBlade", "Rotor", "Shaft",
           "ModelError", "RotortrainError", "ModalResult", "Mode", "from_dict", "load_file",
           "loads", "loads_json", "replace_element", "model_to_dict", "get_parameter", "parameter_keys", "with_parameters", "KinematicGroup", "kinematic_groups", "rigid_body_shape",
           "Spring", "springs"]
