"""Refresh the file lists of scikit-sundae's wheels kept here.

tests/test_sundials_finder.py runs `systems.simulation.compiled.sundials`'s
finder on the files each wheel installs (its RECORD, what
``importlib.metadata.files`` lists once it is installed), one list per platform
scikit-sundae ships.  This script downloads the wheels (pip, binary only, no
dependencies) into a temporary folder and rewrites the lists::

    python tests/data/refresh_wheel_lists.py [VERSION]
"""

import csv
import io
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

HERE = Path(__file__).parent
VERSION = '1.2.0'
PYTHON = '3.11'
#: The wheels' platform tags (scikit-sundae 1.2.0 has no Linux aarch64
#: wheel, and its Intel macOS wheel is tagged macosx_11_0_x86_64).
PLATFORMS = ('manylinux_2_17_x86_64', 'macosx_11_0_arm64',
             'macosx_11_0_x86_64', 'win_amd64')


def list_path(platform, version=VERSION):
    """The file this script writes for a platform tag."""
    return HERE / f'scikit_sundae-{version}-{platform}.txt'


def record(wheel):
    """The paths a wheel's RECORD lists."""
    with zipfile.ZipFile(wheel) as archive:
        name = next(name for name in archive.namelist()
                    if name.endswith('.dist-info/RECORD'))
        text = archive.read(name).decode()
    return [row[0] for row in csv.reader(io.StringIO(text)) if row]


def refresh(version=VERSION):
    for platform in PLATFORMS:
        with tempfile.TemporaryDirectory() as folder:
            subprocess.run(
                [sys.executable, '-m', 'pip', 'download', '--quiet',
                 f'scikit-sundae=={version}', '--no-deps',
                 '--only-binary=:all:', '--platform', platform,
                 '--python-version', PYTHON, '-d', folder], check=True)
            wheel, = Path(folder).glob('*.whl')
            lines = [f'# RECORD of {wheel.name}', *record(wheel)]
        list_path(platform, version).write_text('\n'.join(lines) + '\n')
        print(f'{list_path(platform, version).name}: {len(lines) - 1} files')


if __name__ == '__main__':
    refresh(*sys.argv[1:])
