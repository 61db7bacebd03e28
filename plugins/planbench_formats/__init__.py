"""Built-in map formats: 0/1 text matrices, Moving AI .map/.scen, PNG/PGM images, ROS map_server YAML."""
from planbench import hookimpl

from planbench_formats.image import ImageFormat
from planbench_formats.movingai import MovingAIMap, MovingAIScen
from planbench_formats.rosmap import RosMapFormat
from planbench_formats.text import TextMatrixFormat


@hookimpl
def register_map_formats(register):
    for fmt in (TextMatrixFormat(), MovingAIMap(), MovingAIScen(), ImageFormat(), RosMapFormat()):
        register(fmt)
