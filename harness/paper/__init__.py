"""The paper's experiments: the free-flyer simulator, the runs, Figures 1-6, the claims,
the identification of the model data the paper leaves out, and the runs for any arm."""
