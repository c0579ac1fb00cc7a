# Software of every rule: the xenoloop package and its dependencies
# (pyproject.toml). Used with `snakemake --sdm conda`; the default run uses
# the environment the README's install command made.
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - "-e ../.."
