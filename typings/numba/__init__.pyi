# The part of numba that gatherzoo uses, typed for mypy (numba ships no types): a jitted
# function keeps its Python signature, so calls to the kernels are checked like any other.
from collections.abc import Callable
from typing import TypeVar

_F = TypeVar("_F", bound=Callable[..., object])

def njit(*, cache: bool = ...) -> Callable[[_F], _F]: ...
