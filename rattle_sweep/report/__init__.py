"""What a person reads: ``rattle-sweep report DIR``, the terminal tables, the figures.

=========== ==============================================================
module      job
=========== ==============================================================
results     a result directory read back (:func:`collect`): its cases, RR
            table, resonance bands, expected lines and modes, as stored
tables      one table model (title, header, rows, caption) drawn as rich
            and as markdown; the RR and band tables; the markdown report
console     the rich console: one case, gearbox geometry, modes, sweeps,
            the validation table, the progress bar
plots       the figures (matplotlib is imported only here, only when asked)
html        ``report --html``: one self-contained interactive page (plotly)
sound_plot  the PNG twin of the page's loudness and sharpness figure
=========== ==============================================================

The report reads what the sweep stored (datasets and each file's metadata);
it recomputes no physics.
"""
