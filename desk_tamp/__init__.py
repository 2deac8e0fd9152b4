"""desk-tamp: task-and-motion planning for a UR5e that tidies a desk.

Importing the package does no work and pulls in no simulator or vision stack;
import the submodules you need (``desk_tamp.scene``, ``desk_tamp.symbolic``).
"""

__version__ = "0.1.0"
