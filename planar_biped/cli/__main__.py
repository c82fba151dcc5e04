"""``python -m planar_biped.cli``: the same as the ``planar-biped`` script."""

from planar_biped.cli.parser import run

run()
