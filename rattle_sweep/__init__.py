"""rattle-sweep: idle gear rattle of manual transaxles, in batch.

================= ===============================================================
module            job
================= ===============================================================
_numba_cache      keys Numba's on-disk cache on the kernel sources (runs first)
errors            ``InputError``: one line per bad field, naming it
schema            declarative checks of TOML tables (types, ranges, unknown keys)
readers           the TOML, record (CSV/Parquet) and measured-spectrum readers
lubricant         viscosity-temperature laws (Walther, Vogel, exponential, fixed)
geometry          involute helical mesh geometry and the tabulated line integrals
tables            mesh tables built once per geometry, cached in memory and on disk
gearbox/          the gearbox format: ``schema`` (keys), ``records`` (frozen SI
                  records), ``reading`` (TOML -> checked -> records), built-ins
excitation        the ``Excitation`` record and the input series (orders, record,
                  scale, seeded cycle-to-cycle variability)
model             resolve a gearbox + overrides into one ``Case``; pack kernel arrays
status            every status a case can end with: code -> name -> meaning
solve             static state and the kernel run of one case (worker-safe)
compute           one case to a ``CaseResult`` of plain columns (worker-safe)
simulation        ``simulate()``: one case end to end, as DataFrames
metrics           per-wheel, per-shaft metrics, spectra channels, expected lines
spectra           anti-alias decimation and amplitude spectra
casing            the casing's response at the sensors from the bearing loads (§12)
sound             the sound at a listener (§14): radiator or NTF, calibrated WAV files
psychoacoustics   loudness, sharpness, roughness (MoSQITo), LAeq, impulsiveness
loudness_decay    MoSQITo's ISO 532-1 nonlinear decay, compiled (same arithmetic)
modes             linearised natural frequencies about the static state
peaks             peak labels by source, the maximum order, the resonance band
ranges            the ``start:stop:step`` range grammar
axes              the named sweep axes (keyword, unit) and axis-name lookup
fields            gearbox fields by dotted path (``meshes.5th.backlash_um``, ``*``)
sweep             sweep planning and parallel execution (joblib / Dask)
sampling          tolerance Monte Carlo: qmc points, truncated ppf, Wilson, ranks
onset             the onset search: bracketing grid, bisection, crossing rows
design            sample and onset studies run in a directory on the sweep engine
worker            what a sweep worker runs (no pandas, no pyarrow in workers)
study             study TOML files, the built-in studies (package data)
storage           the atomic writer, Parquet datasets, resume, ``load()``
report/           ``results`` (a directory read back), ``tables`` (one table model,
                  rich and markdown), ``console`` (terminal output), ``plots``,
                  ``html`` (the interactive page)
validation        the paper's claims (MODEL.md §11) at 0.9/1.0/1.1x: verdicts
request           one study request (``CaseSpec``, ``Grid``/``Sample``/``Onset``,
                  ``RunOptions``) and ``run_study``, which every sweep verb calls
parsers           the request's text forms: ranges, ``AXIS=VALUE``, ``LOW:HIGH``, laws
cli               the ``rattle-sweep`` command (typer), a thin shell
================= ===============================================================

The kernels (``rattle_sweep.kernels``, source in ``kernels/``) are tabled in
their own package docstring; ``kernels.layout`` names every index they share.

Data flows one way: TOML / CLI options -> a request (``run_study``) -> validated
model -> packed arrays -> kernel -> raw arrays -> metrics, spectra -> Parquet -> pandas.
"""

from . import _numba_cache

_numba_cache.configure()

__version__ = "0.2.0"

__all__ = ["simulate", "load", "run_study", "CaseSpec", "Grid", "Sample", "Onset", "RunOptions",
           "__version__"]
REQUEST = ("run_study", "CaseSpec", "Grid", "Sample", "Onset", "RunOptions")  # request.py


def __getattr__(name: str) -> object:
    # Lazy: workers import the kernels without pulling in pandas.
    if name == "simulate":
        from .simulation import simulate

        return simulate
    if name == "load":
        from .storage import load

        return load
    if name in REQUEST:
        from . import request

        return getattr(request, name)
    raise AttributeError(name)
