"""ament_python packaging of strainbeam_ros.

Works three ways:
* ``colcon build`` (ROS 2): console scripts land in
  ``install/strainbeam_ros/lib/strainbeam_ros`` (setup.cfg), where
  ``ros2 run strainbeam_ros wing_node`` looks; config and launch files in
  ``install/strainbeam_ros/share/strainbeam_ros``.
* ``pip install .``: data files under ``<sys.prefix>/share/strainbeam_ros``.
* ``pip install -e .``: the files are found in the source checkout.
:mod:`strainbeam_ros.resources` finds the packaged files in all three cases.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "strainbeam_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    description="Strain-based geometrically nonlinear beams (Su & Cesnik 2011) "
                "and a real-time ROS 2 wing node",
    packages=find_packages(include=[PACKAGE, PACKAGE + ".*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml", "LICENSE"]),
        ("share/" + PACKAGE + "/config", sorted(glob("config/*.yaml") + glob("config/*.csv"))),
        ("share/" + PACKAGE + "/launch", sorted(glob("launch/*.py"))),
    ],
    python_requires=">=3.10",
    install_requires=["numpy", "scipy", "numba>=0.58", "PyYAML"],
    extras_require={
        "rerun": ["rerun-sdk==0.41.*", "pyarrow"],
        # strainbeam campaign / envelope (docs/campaigns.md)
        "campaign": ["dask[distributed]", "pyarrow", "matplotlib", "bokeh>=3.1"],
        "test": ["pytest"],
    },
    zip_safe=False,
    maintainer="Strainbeamros maintainers",
    maintainer_email="maintainers@users.noreply.strainbeamros.example",
    license="Apache-2.0",
    license_files=["LICENSE"],
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "strainbeam = strainbeam_ros.cli:main",
            "wing_node = strainbeam_ros.node.wing_node:main",
            "load_player = strainbeam_ros.node.load_player:main",
            "motion_player = strainbeam_ros.node.motion_player:main",
        ],
    },
)
