"""The generated C on other machines: cross builds, embedded tables, runs under emulation."""
