#!/usr/bin/env python3
"""Print the venv's installed PyPI distributions as pins, for requirements.txt.

``pip freeze`` also lists the egg-info records that the ros-jazzy wheels carry for the ROS
packages inside them (``action_msgs==2.0.3`` ...), which are not on PyPI; only ``.dist-info``
records are real distributions. Run with the venv's Python:
``.venv/bin/python scripts/freeze_requirements.py``.
"""

import importlib.metadata as md

SKIP = {'pip', 'setuptools', 'lfd_ros', 'lfd-ros'}


def main() -> None:
    rows = set()
    for dist in md.distributions():
        path = str(getattr(dist, '_path', ''))
        name = dist.metadata['Name']
        if path.endswith('.dist-info') and name.lower() not in SKIP:
            rows.add(f'{name}=={dist.version}')
    for row in sorted(rows, key=str.lower):
        print(row)


if __name__ == '__main__':
    main()
