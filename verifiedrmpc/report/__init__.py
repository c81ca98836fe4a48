"""The HTML verification report: one self-contained file (Jinja2 with autoescape, matplotlib
figures inlined as SVG, no external resource), rendered from a certificate."""

from .render import render_report

__all__ = ["render_report"]
