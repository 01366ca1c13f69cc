"""The AVL (optvl) harness lives in the package (awevsm._avl) so `awevsm validate` can use it."""

from awevsm._avl import *  # noqa: F401,F403
from awevsm._avl import _LOCK, _fd1_to_devnull, avl_derivatives, write_avl_file  # noqa: F401
