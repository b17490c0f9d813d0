"""The reproduction's page and one Meshcat recording in a real browser (headless
Chromium driven by Selenium): every image loads, the console stays free of errors,
the first screen (1280 x 800, unscrolled) holds the summary and figures, and the
recording's scene holds the robot's geometry, link by link.

The page comes from a small reproduction (one map per map study, E3 on the ideal
platform, cut short, the hardware-region study on one grid point). The test skips,
naming what is missing, only where Chromium, chromedriver or Selenium is absent;
.ci/run installs them.
"""

import shutil
import time
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import pytest


CHROMIUM = ("chromium", "chromium-browser", "google-chrome")
# As root and offline: no sandbox, no GPU, and nothing that reaches the network.
CHROMIUM_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--enable-unsafe-swiftshader",  # WebGL in software, for a local file
)
JUSTIN_URDF = Path(__file__).parents[1] / "models" / "rollin_justin" / "rollin_justin.urdf"
RECORDING = Path("experiments") / "e3_ideal_with" / "recording.html"

def _browser_parts():
    """(chromium, chromedriver) paths; skips the test naming whatever is missing."""
    missing = []
    try:
        import selenium  # noqa: F401
    except ImportError:
        missing.append("the Python package selenium (pip install -e '.[test]')")
    chromium = next((path for path in map(shutil.which, CHROMIUM) if path), None)
    if chromium is None:
        missing.append("a Chromium binary (apt-get install chromium)")
    driver = shutil.which("chromedriver")
    if driver is None:
        missing.append("chromedriver (apt-get install chromium-driver)")
    if missing:
        pytest.skip("NO BROWSER TEST: missing " + "; ".join(missing))
    return chromium, driver


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    chromium, driver = _browser_parts()
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    options = Options()
    options.binary_location = chromium
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={tmp_path_factory.mktemp('chromium_profile')}")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    session = webdriver.Chrome(options=options, service=Service(driver))
    yield session
    session.quit()


@pytest.fixture(scope="module")
def page(small_reproduction):
    return small_reproduction[0]  # the run tests/test_reproduce.py checks


def _wait_for(browser, script, timeout=30.0):
    """Polls ``script`` (JavaScript returning a value) until it is truthy; returns it."""
    deadline = time.monotonic() + timeout
    while True:
        value = browser.execute_script(script)
        if value or time.monotonic() > deadline:
            return value
        time.sleep(0.2)


def _console_errors(browser):
    return [entry["message"] for entry in browser.get_log("browser") if entry["level"] == "SEVERE"]


# The images load lazily: bring each into view in turn and wait for it to load (or
# fail, or 10 s); then the sources of those without pixels.
LOAD_EVERY_IMAGE = """
const done = arguments[arguments.length - 1];
(async () => {
    for (const img of document.images) {
        img.scrollIntoView();
        if (!(img.complete && img.naturalWidth > 0)) {
            await new Promise(resolve => {
                img.addEventListener("load", resolve, {once: true});
                img.addEventListener("error", resolve, {once: true});
                setTimeout(resolve, 10000);
            });
        }
    }
    done(Array.from(document.images)
        .filter(img => !(img.complete && img.naturalWidth > 0))
        .map(img => img.getAttribute("src")));
})();
"""


def test_every_image_of_the_page_loads_without_console_errors(browser, page):
    browser.get((page / "index.html").as_uri())
    count = browser.execute_script("return document.images.length")
    assert count >= 6  # Fig. 4, Justin's map, the lag map, E3's runs and the region
    browser.set_script_timeout(300)
    assert browser.execute_async_script(LOAD_EVERY_IMAGE) == []
    sources = browser.execute_script("return Array.from(document.images).map(i => i.getAttribute('src'))")
    assert "hardware_region/region.png" in sources
    assert _console_errors(browser) == []


# What of the page a 1280 x 800 window shows unscrolled: whether the summary's heading
# is in it, and the sources of the images wholly inside it that have loaded.
FIRST_SCREEN = """
const inside = el => { if (!el) return false; const r = el.getBoundingClientRect();
    return r.top >= 0 && r.left >= 0 && r.bottom <= innerHeight && r.right <= innerWidth; };
return {
    summary: inside(document.querySelector("#summary h2")),
    failures: !!document.querySelector("#summary ul.failures, #summary p.held"),
    figures: Array.from(document.images)
        .filter(img => inside(img) && img.complete && img.naturalWidth > 0)
        .map(img => img.getAttribute("src")),
};
"""


def test_the_first_screen_shows_the_summary_and_figures(browser, page):
    browser.set_window_size(1280, 800)
    browser.get((page / "index.html").as_uri())
    browser.execute_script("window.scrollTo(0, 0)")
    _wait_for(browser, "return Array.from(document.images).slice(0, 3).every(i => i.complete)")
    shown = browser.execute_script(FIRST_SCREEN)
    assert shown["summary"] and shown["failures"], shown
    assert "fig4/stiffness_1/polemap.png" in shown["figures"], shown
    assert len(shown["figures"]) >= 3, shown


def _visuals_per_link(urdf):
    """{link name: number of <visual> elements} of a URDF."""
    root = ElementTree.parse(urdf).getroot()
    counts = {link.get("name"): len(link.findall("visual")) for link in root.findall("link")}
    return {name: n for name, n in counts.items() if n}


# The meshes under each link's folder of Meshcat's scene tree, /drake/visualizer/<model>/<link>.
SCENE_MESHES = """
const model = viewer.scene_tree.find(["drake", "visualizer", arguments[0]]);
const counts = {};
for (const [link, node] of Object.entries(model.children)) {
    let meshes = 0;
    if (node.object) node.object.traverse(o => { if (o.isMesh) meshes++; });
    counts[link] = meshes;
}
return counts;
"""


def test_the_recording_shows_the_robot_geometry(browser, page):
    browser.get((page / RECORDING).as_uri())
    # The recording decodes its embedded scene asynchronously (fetch of a data: URL).
    loaded = _wait_for(browser, (
        "return typeof viewer !== 'undefined' && "
        "Object.keys(viewer.scene_tree.find(['drake', 'visualizer']).children).length > 0"
    ))
    assert loaded
    meshes = browser.execute_script(SCENE_MESHES, "rollin_justin")
    expected = _visuals_per_link(JUSTIN_URDF)
    assert len(expected) >= 10
    assert {link: n for link, n in meshes.items() if n} == expected
    assert _console_errors(browser) == []
