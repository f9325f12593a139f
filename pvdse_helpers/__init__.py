"""pvdse: the reproducible companion to *Data-Driven Dynamic State Estimation of
Photovoltaic Systems via Sparse Regression Unscented Kalman Filter*.

The science lives in small modules: ``systems`` (the PV plants), ``features`` (models
as feature library times Xi), ``simulate``, ``identify``, ``observability``,
``estimate``, ``metrics``, ``microgrid``, ``claims``, ``plots``; ``build`` runs the
notebooks and the book.
"""
__version__ = "0.1.0"
