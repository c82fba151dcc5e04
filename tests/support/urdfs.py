"""Small URDFs the tests build robots from."""

PENDULUM = """<?xml version="1.0"?>
<robot name="pendulum">
  <link name="base">
    <inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
  </link>
  <joint name="swing" type="revolute">
    <parent link="base"/><child link="bob"/><origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="10"/>
  </joint>
  <link name="bob">
    <inertial><origin xyz="0 0 -1"/><mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
</robot>
"""


def similar_human(path, factor: float):
    """The 80 kg / 1.8 m human with every length times ``factor`` and every mass times
    factor^3 (equal density), its effort limits scaled as m g l (factor^4) and its velocity
    limits as sqrt(g / l): dynamically similar, so its gaits at speed v sqrt(factor) are the
    human's at v. Written to ``path``; returns it."""
    import re
    from pathlib import Path

    from planar_biped.model.anthropometry import five_link_urdf, winter_segments

    text = five_link_urdf(winter_segments(1.8 * factor, 80.0 * factor**3), "similar_human")
    text = re.sub(r'effort="1000"', f'effort="{1000 * factor**4:.6g}"', text)
    text = re.sub(r'velocity="30"', f'velocity="{30 / factor**0.5:.6g}"', text)
    Path(path).write_text(text)
    return Path(path)
