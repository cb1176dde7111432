"""The C harness driver and the independent numpy reference (``harness.reference``)."""
