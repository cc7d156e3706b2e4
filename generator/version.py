"""flexarm's version, in a module of its own: every stage names it in what it writes, and none
should have to import the package's top level (which re-exports the stages) to read it."""
__version__ = "0.1.0"
