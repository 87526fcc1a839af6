"""Finding SUNDIALS in scikit-sundae's wheels, on every platform it ships.

The finder runs on the real file lists of scikit-sundae 1.2.0's wheels
(tests/data, refreshed by tests/data/refresh_wheel_lists.py); the build
check on the configuration scikit-sundae records.  Each failure is a
typed `UnavailableError` that names its reason.
"""

import importlib.metadata
from pathlib import PurePosixPath

import pytest

from systems.simulation.compiled import sundials
from systems.simulation.compiled.sundials import (
    BuildTypesError,
    Libraries,
    LibraryError,
    VersionError,
    check_build,
    find_libraries,
)
from tests.data.refresh_wheel_lists import PLATFORMS, list_path

LINUX, MAC, WINDOWS = ('scikit_sundae.libs/', 'sksundae/.dylibs/',
                       'scikit_sundae.libs/')
#: Platform tag: sys.platform, and the five libraries as each wheel has
#: them (cvode, core and nvecserial carry SUNDIALS 7.9.0, the matrix and
#: linear solver 5.9.0).
EXPECTED = {
    'manylinux_2_17_x86_64': ('linux', Libraries(
        core=LINUX + 'libsundials_core-943007ef.so.7.9.0',
        nvecserial=LINUX + 'libsundials_nvecserial-9988a993.so.7.9.0',
        sunmatrixdense=LINUX + 'libsundials_sunmatrixdense-8c90dba9.so.5.9.0',
        sunlinsoldense=LINUX + 'libsundials_sunlinsoldense-9a8418e7.so.5.9.0',
        cvode=LINUX + 'libsundials_cvode-cf29dc23.so.7.9.0')),
    'macosx_11_0_arm64': ('darwin', Libraries(
        core=MAC + 'libsundials_core.7.9.0.dylib',
        nvecserial=MAC + 'libsundials_nvecserial.7.9.0.dylib',
        sunmatrixdense=MAC + 'libsundials_sunmatrixdense.5.9.0.dylib',
        sunlinsoldense=MAC + 'libsundials_sunlinsoldense.5.9.0.dylib',
        cvode=MAC + 'libsundials_cvode.7.9.0.dylib')),
    'win_amd64': ('win32', Libraries(
        core=WINDOWS + 'sundials_core-db7c109a212c741d607a8303de169253.dll',
        nvecserial=WINDOWS
        + 'sundials_nvecserial-ad0f5d5b3c1c1d3204826466352222c4.dll',
        sunmatrixdense=WINDOWS
        + 'sundials_sunmatrixdense-348f0d582c503317e1167d56c67b3b40.dll',
        sunlinsoldense=WINDOWS
        + 'sundials_sunlinsoldense-47108f1fb8584c4fcbff7d7a64e5ec45.dll',
        cvode=WINDOWS
        + 'sundials_cvode-163885f2d7d421bf831611461f98851c.dll')),
}
#: The Intel Mac wheel is laid out as the arm64 one.
EXPECTED['macosx_11_0_x86_64'] = EXPECTED['macosx_11_0_arm64']

#: The configuration scikit-sundae 1.2.0's wheels record.
CONFIG = {'SUNDIALS_VERSION': '7.9.0', 'SUNDIALS_FLOAT_TYPE': 'double',
          'SUNDIALS_INT_TYPE': 'int'}


def wheel_files(platform):
    """A wheel's files as ``importlib.metadata.files`` gives them."""
    lines = list_path(platform).read_text().splitlines()
    return [PurePosixPath(line) for line in lines
            if line and not line.startswith('#')]


def test_every_wheel_list_is_kept():
    assert set(EXPECTED) == set(PLATFORMS)
    assert all(list_path(platform).exists() for platform in PLATFORMS)


@pytest.mark.parametrize('platform', PLATFORMS)
def test_the_finder_finds_the_five_libraries_of_each_wheel(platform):
    system, expected = EXPECTED[platform]
    found = find_libraries(wheel_files(platform), system)
    assert Libraries(*map(str, found)) == expected


@pytest.mark.parametrize('platform', PLATFORMS)
def test_a_wheel_is_not_read_with_another_platform_s_layout(platform):
    system, _ = EXPECTED[platform]
    for other in {'linux', 'darwin', 'win32'} - {system}:
        with pytest.raises(LibraryError, match="0 SUNDIALS 'core'"):
            find_libraries(wheel_files(platform), other)


@pytest.mark.parametrize('platform', PLATFORMS)
def test_a_missing_library_is_named(platform):
    system, expected = EXPECTED[platform]
    files = [file for file in wheel_files(platform)
             if str(file) != expected.cvode]
    with pytest.raises(LibraryError, match="0 SUNDIALS 'cvode'"):
        find_libraries(files, system)


def test_two_candidates_are_refused_not_chosen_between():
    files = wheel_files('manylinux_2_17_x86_64')
    files.append(PurePosixPath('scikit_sundae.libs/'
                               'libsundials_cvode-0123abcd.so.7.8.0'))
    with pytest.raises(LibraryError, match="2 SUNDIALS 'cvode'"):
        find_libraries(files, 'linux')


def test_a_platform_without_a_layout_is_named():
    with pytest.raises(LibraryError, match='no layout is known for aix'):
        find_libraries(wheel_files('manylinux_2_17_x86_64'), 'aix')


def test_the_wheels_build_passes_the_check():
    assert check_build(CONFIG) == (7, 9, 0)


@pytest.mark.parametrize('version', ['8.0.0', '6.7.0', '70.1.0'])
def test_another_major_version_is_refused(version):
    with pytest.raises(VersionError, match=f'SUNDIALS {version}'):
        check_build({**CONFIG, 'SUNDIALS_VERSION': version})


@pytest.mark.parametrize('version', ['7', '7.x', '', None])
def test_a_version_that_does_not_parse_is_refused(version):
    with pytest.raises(VersionError, match='not major.minor.patch'):
        check_build({**CONFIG, 'SUNDIALS_VERSION': version})


def test_a_later_7_release_and_a_suffix_pass():
    assert check_build({**CONFIG, 'SUNDIALS_VERSION': '7.10.2-dev.1'}) \
        == (7, 10, 2)


@pytest.mark.parametrize('index', ['long int', 'int64', None])
def test_a_64_bit_index_is_refused(index):
    with pytest.raises(BuildTypesError, match='sunindextype'):
        check_build({**CONFIG, 'SUNDIALS_INT_TYPE': index})


def test_a_single_precision_build_is_refused():
    with pytest.raises(BuildTypesError, match='sunrealtype'):
        check_build({**CONFIG, 'SUNDIALS_FLOAT_TYPE': 'float'})


# -- load(): the installed distribution ------------------------------------

def test_load_checks_the_installed_build_and_finds_its_libraries():
    installed = find_libraries(importlib.metadata.files('scikit-sundae'))
    assert all(file.locate().exists() for file in installed)
    _, _, version = sundials.load()
    assert sundials.parse_version(version)[0] == sundials.MAJOR


@pytest.fixture
def fresh(monkeypatch):
    """`sundials.load` as in a process that has not loaded SUNDIALS yet."""
    monkeypatch.setattr(sundials, '_loaded', None)
    monkeypatch.setattr(sundials, '_refused', None)


@pytest.mark.parametrize('config, error', [
    ({**CONFIG, 'SUNDIALS_INT_TYPE': 'long int'}, BuildTypesError),
    ({**CONFIG, 'SUNDIALS_VERSION': '6.7.0'}, VersionError),
    # A build that says 7.8.0 beside a library that says 7.9.0.
    ({**CONFIG, 'SUNDIALS_VERSION': '7.8.0'}, VersionError),
])
def test_load_refuses_a_build_it_was_not_written_for(fresh, monkeypatch,
                                                     config, error):
    monkeypatch.setattr(sundials, '_build_config', lambda: config)
    with pytest.raises(error):
        sundials.load()


def test_a_refusal_stands_for_the_process(fresh, monkeypatch):
    real = sundials._build_config
    monkeypatch.setattr(sundials, '_build_config', lambda: {
        **CONFIG, 'SUNDIALS_INT_TYPE': 'long int'})
    with pytest.raises(BuildTypesError):
        sundials.load()
    monkeypatch.setattr(sundials, '_build_config', real)
    with pytest.raises(BuildTypesError, match='sunindextype'):
        sundials.load()


def test_load_names_a_missing_distribution(fresh, monkeypatch):
    def files(name):
        raise importlib.metadata.PackageNotFoundError(name)
    monkeypatch.setattr(importlib.metadata, 'files', files)
    with pytest.raises(LibraryError, match='scikit-sundae is not installed'):
        sundials.load()


def test_load_names_a_function_the_library_lacks(fresh, monkeypatch):
    monkeypatch.setitem(sundials._SIGNATURES, 'CVodeNoSuchFunction',
                        ('cvode', None, []))
    monkeypatch.setattr(sundials, 'NAMES',
                        (*sundials.NAMES, 'CVodeNoSuchFunction'))
    with pytest.raises(VersionError, match='no function CVodeNoSuchFunction'):
        sundials.load()


def test_a_refused_build_is_reported_and_the_next_route_taken(fresh,
                                                              monkeypatch):
    from systems.simulation import compiled, routes
    from systems.simulation.routes import cvode
    monkeypatch.delenv(compiled.ENVIRONMENT, raising=False)
    monkeypatch.delenv(cvode.ENVIRONMENT, raising=False)
    monkeypatch.setattr(sundials, '_build_config', lambda: {
        **CONFIG, 'SUNDIALS_INT_TYPE': 'long int'})
    status = routes.status()
    assert status.route != 'CVODE'
    assert status.missing['CVODE'].reason.startswith('BuildTypesError')
