"""The validation report: ``python -m reports`` builds reports/_build/report.{html,pdf} from results files."""

from .builder import build

__all__ = ["build"]
