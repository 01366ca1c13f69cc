"""The AVL (optvl) harness lives in the package (awevsm.validation.avl) so `awevsm validate` can use it."""

from awevsm.validation.avl import *  # noqa: F401,F403
from awevsm.validation.avl import _LOCK, _fd1_to_devnull, avl_derivatives, write_avl_file  # noqa: F401
