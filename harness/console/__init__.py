"""The operator console: a static page that teleoperates the free-flyer with the generated C as WebAssembly."""
