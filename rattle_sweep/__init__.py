"""rattle-sweep: idle gear rattle of manual transaxles, in batch.

================= ===============================================================
module            job
================= ===============================================================
_numba_cache      keys Numba's on-disk cache on the kernel sources (runs first)
errors            ``InputError``: one line per bad field, naming it
lubricant         viscosity-temperature laws (Walther, Vogel, exponential, fixed)
geometry          involute helical mesh geometry and the tabulated line integrals
gearbox           the gearbox TOML format: parse, validate, built-ins
excitation        prescribed input-shaft motion (engine orders, measured record)
model             resolve a gearbox + overrides into one case; pack kernel arrays
simulation        ``simulate()``: one case end to end, as DataFrames
metrics           per-wheel and per-shaft metrics from the raw kernel output
spectra           anti-alias decimation and amplitude spectra
modes             linearised natural frequencies about the static state
ranges            the ``start:stop:step`` range grammar
sweep             sweep planning and parallel execution (joblib / Dask)
storage           atomic Parquet writes, resume, ``load()``
reporting         ``rattle-sweep report``: summary tables, impact bands, markdown
plots             the report's figures (matplotlib, imported only when drawing)
cli               the ``rattle-sweep`` command (typer), a thin shell
================= ===============================================================

Data flows one way: TOML / CLI options -> validated model -> packed arrays ->
kernel -> raw arrays -> metrics, spectra -> Parquet -> pandas.
"""

from . import _numba_cache

_numba_cache.configure()

__version__ = "0.1.0"

__all__ = ["simulate", "load", "__version__"]


def __getattr__(name):
    # Lazy: workers import the kernels without pulling in pandas.
    if name == "simulate":
        from .simulation import simulate

        return simulate
    if name == "load":
        from .storage import load

        return load
    raise AttributeError(name)
