# Conda environment for fttools, for readers who use conda instead of the
# pip-based "make" setup. The pins are those of requirements.lock (which is
# what CI tests; tests/test_environment.py keeps the two in step). Packages
# that conda-forge does not carry come from PyPI through pip.
#
#   conda env create -f environment.yml && conda activate fttools
name: fttools
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  # runtime
  - numpy=2.4.6
  - scipy=1.17.1
  - matplotlib=3.11.2
  - control=0.10.2
  - tqdm=4.70.1
  # book
  - jupyter-book=1.0.4.post1
  - ipykernel=7.4.0
  - jupyterlab=4.6.7
  # tests
  - pytest=9.2.0
  - pytest-xdist=3.9.0
  - nbval=0.11.0
  - hypothesis=6.173.2
  - ruff=0.17.7
  # sweeps on a Dask cluster (optional extra "dask"; also used by the tests)
  - distributed=2026.11.0
  - pip:
      - sphinx-mathjax-offline==0.0.2
      # drives Debian's chromium (apt-get install chromium) in the browser test
      - playwright==1.66.0
      # spatial arms from a URDF (optional extra "robots"): pinocchio and the Panda's URDF
      - pin==4.1.0
      - example-robot-data==6.0.0
      - -e .
