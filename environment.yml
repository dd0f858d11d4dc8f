# Conda environment for flexlab (conda-forge). Kept in step with pyproject.toml by tests/packaging_test.py.
#   conda env create -f environment.yml && conda activate flexlab && pip install --no-deps -e .
# The pinned versions that reproduce the committed notebook outputs are in constraints.txt.
name: flexlab
channels:
  - conda-forge
dependencies:
  - python>=3.11
  - pip
  # the package
  - control>=0.10.1
  - numpy>=1.26
  - scipy>=1.11
  - matplotlib>=3.8
  - ipywidgets>=8.1
  - tqdm>=4.66
  # lab: running the notebooks
  - jupyterlab>=4.2
  - ipykernel>=6.29
  - nbformat>=5.10
  - nbclient>=0.10
  - nbconvert>=7.16
  # course: the instructor's tools
  - papermill>=2.6
  # test
  - pytest>=8
  - pytest-xdist>=3.5
  - nbval>=0.11
  - pyyaml>=6
  - packaging>=23
  - pandas>=2.1
  - playwright>=1.45
  - ruff>=0.6
