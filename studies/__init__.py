"""The study files, one per paper figure or question (installed as ``rattle_sweep.studies``).

``rattle-sweep study NAME`` runs a built-in study by its name (``fig16``) as well
as any study file by its path; ``make fig16`` runs ``studies/fig16.toml``.
"""
