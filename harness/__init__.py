"""Everything that builds, runs and measures the generated C: the CLI (``cli``), builds
(``build``, ``paths``), the C harness and teleop loop (``c/``), the independent numpy
reference (``reference``), ``compare``, ``bench``, cross and embedded ``targets``, the
paper's experiments (``paper``) and robustness and accuracy studies (``checks``)."""
