"""Notebook 02 in a real browser: JupyterLab, headless Chromium, a slider.

Sliders that work headless can still fail where students meet them
("Error displaying widget").  This test starts JupyterLab on a local port
with a copy of the notebooks, opens notebook 02 in headless Chromium
(Debian's ``chromium`` and ``chromium-driver``, driven by selenium), runs
every cell, moves the payload slider with the keyboard and checks that the
figure under it is redrawn.  Without a browser it is skipped, saying what
is missing; under ``CI=true`` a missing browser is a failure.
"""

import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

NOTEBOOKS = Path(__file__).parents[1] / 'notebooks'
NOTEBOOK = '02_adaptive_vs_pid.ipynb'
CHROMIUM = '/usr/bin/chromium'
CHROMEDRIVER = '/usr/bin/chromedriver'
#: This machine's network is closed: nothing in Chromium may call out.
CHROMIUM_FLAGS = ('--headless', '--no-sandbox', '--disable-gpu',
                  '--disable-quic', '--no-first-run',
                  '--disable-background-networking',
                  '--disable-component-update', '--disable-sync',
                  '--disable-dev-shm-usage', '--window-size=1400,1000')
#: Longest wait for JupyterLab, for the notebook to run, for a redraw [s].
SERVER_WAIT, RUN_WAIT, REDRAW_WAIT = 60, 300, 60


def _missing():
    """What this test needs and does not find, and how to get it."""
    programs = [path for path in (CHROMIUM, CHROMEDRIVER)
                if not os.access(path, os.X_OK)]
    modules = []
    for module in ('selenium', 'jupyterlab', 'ipywidgets'):
        try:
            __import__(module)
        except ImportError:
            modules.append(module)
    how = (['apt-get install chromium chromium-driver'] if programs else []) \
        + (["pip install -e '.[test]'"] if modules else [])
    return [*programs, *(f'the Python package {m}' for m in modules)], how


@pytest.fixture(scope='module', autouse=True)
def browser_available():
    missing, how = _missing()
    if missing:
        reason = (f"notebook 02 is not tested in a real browser here: "
                  f"{', '.join(missing)} missing ({'; '.join(how)}; CI "
                  f"installs them and fails without them)")
        if os.environ.get('CI') == 'true':
            pytest.fail(reason)
        pytest.skip(reason)


def _free_port():
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


@pytest.fixture(scope='module')
def jupyterlab(tmp_path_factory):
    """URL base, token and log file of a JupyterLab serving a copy of the
    notebooks."""
    root = tmp_path_factory.mktemp('notebooks')
    for path in NOTEBOOKS.glob('*.ipynb'):
        shutil.copy(path, root)       # autosave writes here, not the repo
    runtime = tmp_path_factory.mktemp('jupyter')
    port, token = _free_port(), 'interlaced-browser-test'
    env = {**os.environ, 'JUPYTER_RUNTIME_DIR': str(runtime),
           'JUPYTER_CONFIG_DIR': str(runtime / 'config'),
           'JUPYTERLAB_SETTINGS_DIR': str(runtime / 'settings'),
           'JUPYTERLAB_WORKSPACES_DIR': str(runtime / 'workspaces')}
    env.pop('MPLBACKEND', None)               # the notebook's own backend
    log = open(runtime / 'server.log', 'w')
    server = subprocess.Popen(
        [sys.executable, '-m', 'jupyterlab', '--no-browser', '--allow-root',
         f'--port={port}', '--ServerApp.ip=127.0.0.1',
         f'--ServerApp.root_dir={root}', f'--IdentityProvider.token={token}',
         '--LabApp.expose_app_in_browser=True',
         '--LabApp.extension_manager=readonly',
         '--LabApp.news_url=', '--LabApp.check_for_updates_class='
         'jupyterlab.NeverCheckForUpdate'],
        env=env, stdout=log, stderr=subprocess.STDOUT, cwd=root)
    base = f'http://127.0.0.1:{port}'
    try:
        deadline = time.monotonic() + SERVER_WAIT
        while True:
            try:
                urllib.request.urlopen(f'{base}/api/status?token={token}',
                                       timeout=2).close()
                break
            except OSError:
                if server.poll() is not None or time.monotonic() > deadline:
                    log.flush()
                    pytest.fail('JupyterLab did not start:\n'
                                + (runtime / 'server.log').read_text()[-3000:])
                time.sleep(0.5)
        yield base, token, runtime / 'server.log'
    finally:
        server.terminate()
        try:
            server.wait(timeout=20)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()
        log.close()


@pytest.fixture(scope='module')
def browser(tmp_path_factory):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    profile = tmp_path_factory.mktemp('chromium-profile')
    options.add_argument(f'--user-data-dir={profile}')
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    yield driver
    driver.quit()


#: The open notebook as its model holds it, not as the page shows it
#: (JupyterLab renders cells out of view lazily): whether an output says
#: 'last redraw:', the kernel's status, the code cells not run yet.
#: The notebook's widget among the main area's, found by its path:
#: JupyterLab 4.7 has no current widget in a headless browser, which never
#: has the focus (``shell.currentWidget`` stays null).
NOTEBOOK_WIDGET = (
    "const app = window.jupyterapp;"
    "const w = app && Array.from(app.shell.widgets('main')).find("
    f"  x => x.context && x.context.path === '{NOTEBOOK}');")
NOTEBOOK_STATE = (
    NOTEBOOK_WIDGET +
    "const cells = w.content.model.toJSON().cells;"
    "const text = o => [].concat(o.text || (o.data && o.data['text/plain'])"
    " || []).join('');"
    "return {done: cells.some(c => (c.outputs || []).some("
    "  o => text(o).includes('last redraw:'))),"
    " kernel: w.sessionContext.session.kernel.status,"
    " unrun: cells.flatMap((c, i) => c.cell_type === 'code' &&"
    "  c.execution_count == null ? [i] : [])};")


def _wait(driver, seconds, condition, what, explain=None):
    """`condition`'s value once true; it is asked again where an element
    it reads was replaced meanwhile (a figure redrawn).  After `seconds`,
    an AssertionError says `what`, then `explain(driver)` where given,
    then how the page ends."""
    from selenium.common.exceptions import (
        StaleElementReferenceException,
        TimeoutException,
    )
    from selenium.webdriver.support.ui import WebDriverWait
    try:
        return WebDriverWait(
            driver, seconds, poll_frequency=0.5,
            ignored_exceptions=(StaleElementReferenceException,)).until(
                lambda d: condition(d))
    except TimeoutException as error:
        why = f"; {explain(driver)}" if explain else ''
        text = driver.find_element('tag name', 'body').text[-2000:]
        raise AssertionError(f"{what} (after {seconds} s){why}; the page "
                             f"ends with:\n{text}") from error


def _figure_under(slider):
    """The src of the image in the output widget below the slider."""
    box = slider.find_element(
        'xpath', "ancestor::div[contains(@class, 'widget-vbox')][1]")
    images = box.find_elements('css selector', '.jp-OutputArea img, img')
    return images[0].get_attribute('src') if images else None


@pytest.mark.slow
def test_payload_slider_redraws_the_figure_in_jupyterlab(jupyterlab,
                                                          browser):
    from selenium.webdriver.common.keys import Keys
    base, token, server_log = jupyterlab
    browser.get(f'{base}/lab/tree/{NOTEBOOK}?token={token}&reset')
    _wait(browser, RUN_WAIT, lambda d: d.execute_script(
        NOTEBOOK_WIDGET +
        "return !!(w && w.sessionContext && w.sessionContext.session &&"
        " w.sessionContext.session.kernel &&"
        " w.sessionContext.session.kernel.status === 'idle');"),
        'the notebook did not open with an idle kernel')
    # Made the current widget (as a click on its tab would), so that the
    # notebook commands act on it.
    browser.execute_script(
        NOTEBOOK_WIDGET + "app.shell.activateById(w.id);"
        "app.commands.execute('notebook:run-all-cells');")
    # The last cell prints the redraw time once the slider cell has run:
    # its output (not its source, which holds the same words) and an idle
    # kernel say that every cell has run, so that the slider's message is
    # not queued behind cells still running (under load, cold caches).
    # Both are read from the notebook's model: the page may not have
    # rendered a cell out of view.
    def ran(driver):
        state = driver.execute_script(NOTEBOOK_STATE)
        return state['done'] and state['kernel'] == 'idle'

    def describe(driver):
        state = driver.execute_script(NOTEBOOK_STATE)
        return (f"kernel {state['kernel']}, the output 'last redraw:' "
                f"{'shown' if state['done'] else 'missing'}, code cells "
                f"not run: {state['unrun'] or 'none'}; JupyterLab's log "
                f"ends with:\n{server_log.read_text()[-1500:]}")

    _wait(browser, RUN_WAIT, ran, 'the notebook did not run to its end',
          explain=describe)
    print(describe(browser))                  # shown if the test fails
    assert not browser.execute_script(NOTEBOOK_STATE)['unrun']
    page = browser.find_element('tag name', 'body').text
    assert 'Error displaying widget' not in page
    assert 'Traceback' not in page
    slider = _wait(browser, REDRAW_WAIT, lambda d: (d.find_elements(
        'css selector', '.widget-slider .noUi-handle') or [None])[-1],
        'no slider on the page')
    before = _wait(browser, REDRAW_WAIT, lambda d: _figure_under(slider),
                   'no figure under the slider')
    readout = slider.find_element(
        'xpath', "ancestor::div[contains(@class, 'widget-slider')][1]"
        "//div[contains(@class, 'widget-readout')]")
    assert readout.text.strip() in ('1', '1.00')
    browser.execute_script("arguments[0].scrollIntoView();", slider)
    slider.click()
    slider.send_keys(Keys.ARROW_RIGHT)        # one step: payload x1.25
    _wait(browser, REDRAW_WAIT, lambda d: readout.text.strip() != '1.00'
          and readout.text.strip() != '1', 'the slider did not move')
    after = _wait(browser, REDRAW_WAIT, lambda d: (
        _figure_under(slider) not in (None, before)
        and _figure_under(slider)), 'the figure was not redrawn')
    assert after.startswith('data:image/png')
    assert 'Error displaying widget' not in browser.find_element(
        'tag name', 'body').text
