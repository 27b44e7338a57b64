"""The paper's closed forms, one module per section.

- :func:`empty_constant`: case (i), Sec. II A.
- :func:`empty_linear`: case (i'), Sec. II B.
- :func:`critical_pile`: case (ii), Sec. III.

Core package: NumPy only.
"""

from .empty_constant import EmptyConstant, empty_constant

__all__ = ["EmptyConstant", "empty_constant"]
from .critical_pile import CriticalPileSolution, critical_pile
from .empty_linear import EmptyLinear, empty_linear

__all__ += ["CriticalPileSolution", "EmptyLinear", "critical_pile", "empty_linear"]
