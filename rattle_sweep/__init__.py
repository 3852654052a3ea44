"""rattle-sweep: idle gear rattle of manual transaxles, in batch.

================= ===============================================================
module            job
================= ===============================================================
_numba_cache      keys Numba's on-disk cache on the kernel sources (runs first)
errors            ``InputError``: one line per bad field, naming it
schema            declarative checks of TOML tables (types, ranges, unknown keys)
lubricant         viscosity-temperature laws (Walther, Vogel, exponential, fixed)
geometry          involute helical mesh geometry and the tabulated line integrals
gearbox           the gearbox TOML format: parse, validate, built-ins
excitation        prescribed input-shaft motion (engine orders, measured record)
model             resolve a gearbox + overrides into one case; pack kernel arrays
solve             static state and the kernel run of one case (worker-safe)
compute           one case to plain result columns (worker-safe, no pandas)
simulation        ``simulate()``: one case end to end, as DataFrames
metrics           per-wheel and per-shaft metrics from the raw kernel output
spectra           anti-alias decimation and amplitude spectra
modes             linearised natural frequencies about the static state
peaks             spectral peaks labelled by source; the resonance band
ranges            the ``start:stop:step`` range grammar
sweep             sweep planning and parallel execution (joblib / Dask)
worker            what a sweep worker runs (no pandas, no pyarrow in workers)
study             study TOML files: a named sweep with overrides
storage           atomic Parquet writes, resume, ``load()``
reporting         ``rattle-sweep report``: summary tables, resonance bands, markdown
plots             the report's figures (matplotlib, imported only when drawing)
report            rich terminal tables (cases, geometry, modes, sweeps, verdicts)
validation        the paper's claims (MODEL.md §11) as computed verdicts
cli               the ``rattle-sweep`` command (typer), a thin shell
================= ===============================================================

Data flows one way: TOML / CLI options -> validated model -> packed arrays ->
kernel -> raw arrays -> metrics, spectra -> Parquet -> pandas.
"""

from . import _numba_cache

_numba_cache.configure()

__version__ = "0.2.0"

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
