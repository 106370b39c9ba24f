"""gslc: a compiler-style toolchain for PatternGSL garment sewing patterns."""
from .ir import Arc, Cubic, EdgeRef, Garment, Line, Meta, Panel, Placement, Quadratic, Stitch
from .diagnostics import Diagnostic, Severity
from .parse import parse, read_file, ParseResult
from .document import print_gsl

__version__ = "0.1.0"
__all__ = ["Arc", "Cubic", "EdgeRef", "Garment", "Line", "Meta", "Panel", "Placement", "Quadratic",
           "Stitch", "Diagnostic", "Severity", "parse", "read_file", "ParseResult", "print_gsl"]
