"""The ``planar-biped`` command line: the parser (:mod:`~planar_biped.cli.parser`) and the
subcommands (:mod:`~planar_biped.cli.commands`, :mod:`~planar_biped.cli.study_commands`)."""

from planar_biped.cli.parser import build_parser, main, run, version_text

__all__ = ["build_parser", "main", "run", "version_text"]
