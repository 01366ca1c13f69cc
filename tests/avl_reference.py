"""The AVL (optvl) harness lives in the package (awevsm.validation.avl) so `awevsm validate` can use it."""

from awevsm.validation.avl import *  # noqa: F401,F403
from awevsm.validation.avl import AVL_LOCK, avl_derivatives, fortran_stdout_to_devnull, write_avl_file  # noqa: F401
