"""mocapctl's tests (a package, so test modules and tests.support import one way)."""
