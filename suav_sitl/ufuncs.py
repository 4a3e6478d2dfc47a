"""Physics formulas that are NumPy ufuncs and compiled scalar functions at once, built lazily.

A formula written once serves two callers: the compiled kernels (the planner's rollout, the
SITL's step), which call it on scalars, and NumPy code (replays, plots, the flight record),
which calls it on arrays. ``numba.vectorize`` with a signature does both, but it builds the
ufunc's loop as soon as the module is imported: loading the cached kernel and generating its
NumPy loop wrapper with LLVM costs about 0.1 s per formula, over a second for the project's
thirteen, paid by every process that imports the physics, whether it calls them or not.

:func:`physics_ufunc` makes the same frozen, single-signature ufunc, but on first use: the
first call from NumPy, or the first compilation of a kernel that calls it. From then on it
is what ``numba.vectorize([signature], cache=True)`` would have made: the same loop for the
same signature (other input types are cast to it, as NumPy casts for any ufunc), the same
numbers to the last bit.
"""

from __future__ import annotations

from collections.abc import Callable

from numba.core import sigutils
from numba.core.compiler_lock import global_compiler_lock
from numba.np.ufunc.dufunc import DUFunc


class LazyUfunc(DUFunc):
    """A :class:`numba.np.ufunc.dufunc.DUFunc` of one declared signature, compiled when first
    needed and frozen from then on. Whatever signature ``add`` is given, it builds the
    declared one (the ufunc has that one loop, as ``numba.vectorize([signature])``'s)."""

    def __init__(self, py_func: Callable, signature: str, cache: bool = True):
        super().__init__(py_func, cache=cache)
        self._declared = sigutils.normalize_signature(signature)

    def _compile_for_argtys(self, argtys, return_type=None):
        # Whatever types a caller asks for, compile the declared signature once and freeze,
        # as numba.vectorize([signature]) does; other types then cast to it.
        if self._frozen:
            return super()._compile_for_argtys(argtys, return_type)  # raises, as frozen
        args, declared_return = self._declared
        result = super()._compile_for_argtys(args, declared_return)
        self.disable_compile()
        return result

    def compile_now(self) -> LazyUfunc:
        """Build the loop now (it is built on first use otherwise); returns the ufunc.

        Safe from several threads: the first builds it under numba's compiler lock, and
        the others, waiting on the lock, find it built."""
        if not self._frozen:
            with global_compiler_lock:
                if not self._frozen:
                    self._compile_for_argtys(self._declared[0])
        return self

    # Built before NumPy looks for a loop, whichever way the ufunc is called.
    def __call__(self, *args, **kws):
        return super(LazyUfunc, self.compile_now()).__call__(*args, **kws)

    def reduce(self, *args, **kws):
        return super(LazyUfunc, self.compile_now()).reduce(*args, **kws)

    def accumulate(self, *args, **kws):
        return super(LazyUfunc, self.compile_now()).accumulate(*args, **kws)

    def reduceat(self, *args, **kws):
        return super(LazyUfunc, self.compile_now()).reduceat(*args, **kws)

    def outer(self, *args, **kws):
        return super(LazyUfunc, self.compile_now()).outer(*args, **kws)

    def at(self, *args, **kws):
        return super(LazyUfunc, self.compile_now()).at(*args, **kws)

    @property
    def built(self) -> bool:
        """Whether the loop is built (without building it)."""
        return self._frozen

    @property
    def types(self) -> list[str]:
        return self.compile_now().ufunc.types

    @property
    def ntypes(self) -> int:
        return self.compile_now().ufunc.ntypes

    def __reduce__(self):
        # Pickled by reference to the module attribute: a process that unpickles it imports
        # the module, which makes it anew (DUFunc's own reduction drops the declared type).
        return self.__qualname__


def build(*ufuncs: LazyUfunc) -> None:
    """Build the loops of ``ufuncs`` now, for code that must not wait on a first use."""
    for ufunc in ufuncs:
        ufunc.compile_now()


def physics_ufunc(signature: str, cache: bool = True) -> Callable[[Callable], LazyUfunc]:
    """Decorator: ``py_func`` as a :class:`LazyUfunc` of ``signature`` (numba's signature
    text, e.g. ``"float64(float64, float64)"``), its compiled kernel cached on disk."""

    def wrap(py_func: Callable) -> LazyUfunc:
        return LazyUfunc(py_func, signature, cache=cache)

    return wrap
