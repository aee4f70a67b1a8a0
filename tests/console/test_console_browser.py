"""The console in a real browser: Playwright (PyPI) driving Debian's chromium against sim://.

Open the page, start a stroke, ARM and FIRE slot 2:4 through the confirmation and see it
detached, a refusal in words, the emergency stop, a second page read-only, and the watchdog
stopping the stroke after the tab closes. The tests start and stop their own server."""

from __future__ import annotations

import os

import pytest
from console_helpers import PULSE_TOL_US, SOLENOID_2_3, SOLENOID_2_4, us, wait_for

from featherstar.console import server as srv

pytestmark = pytest.mark.browser
playwright_sync = pytest.importorskip("playwright.sync_api")
pytest.importorskip("starlette")

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@pytest.fixture
def browser(tmp_path):
    if not os.path.exists(CHROMIUM):
        pytest.fail("Debian's chromium is missing: apt-get install chromium (bash scripts/test.sh does)",
                    pytrace=False)
    with playwright_sync.sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(str(tmp_path / "profile"), executable_path=CHROMIUM,
                                                   args=ARGS, headless=True)
        try:
            yield ctx
        finally:
            ctx.close()


def _serve(session):
    return srv.Server(srv.create_app(session), "127.0.0.1", 0).start()


@pytest.fixture
def console(make_session):
    s = make_session()  # board watchdog 300 ms
    server = _serve(s)
    yield s, f"http://127.0.0.1:{server.port}/"
    server.stop()


@pytest.fixture
def simavr_console(make_session, simavr_board):
    s = make_session(simavr_board.url)  # board watchdog 300 ms
    server = _serve(s)
    yield s, f"http://127.0.0.1:{server.port}/", simavr_board
    server.stop()


def _message(page):
    return page.locator("#message")


def test_stroke_arm_fire_estop_in_the_browser(browser, console):
    s, url = console
    page = browser.new_page()
    page.goto(url)
    page.wait_for_selector("#role:has-text('you control the robot')")
    page.wait_for_selector("#link-firmware:has-text('fw 1.1.0')")
    # a stroke out of range is refused on the host, with the reason on the page
    page.select_option("#layer1-preset", "custom")
    page.fill("#layer1-amplitude", "60")
    page.click("#layer1-set")
    playwright_sync.expect(_message(page)).to_contain_text("stroke amplitude must be in [0, 40] deg, got 60")
    page.fill("#layer1-amplitude", "30")
    page.click("#layer1-set")
    playwright_sync.expect(_message(page)).to_contain_text("set stroke of layer 1: OK")
    page.click("#layer1-start")
    playwright_sync.expect(page.locator("#layer1-running")).to_have_text("running")
    wait_for(lambda: s.status.running and s.status.layers[0].pulse_us != 1500, timeout=3.0)  # pulses move
    # ARM -> FIRE with the confirmation dialog: slot 2:4 turns detached
    page.click("#slot-2-4")
    page.click("#arm")
    playwright_sync.expect(page.locator("#slot-2-4")).to_have_attribute("data-state", "armed")
    playwright_sync.expect(page.locator("#arm-window")).to_contain_text("armed 2:4")
    page.click("#fire")
    playwright_sync.expect(page.locator("#confirm-text")).to_contain_text("layer 2 slot 4")
    page.click("#confirm-fire")
    playwright_sync.expect(page.locator("#slot-2-4")).to_have_attribute("data-state", "detached")
    playwright_sync.expect(_message(page)).to_contain_text("FIRE 2:4: OK")
    assert (2, 4) in s.status.detached
    # ARM it again: the board refuses, the page says why in words
    page.click("#arm")
    playwright_sync.expect(_message(page)).to_contain_text("refused by the board: slot already detached")
    # the event log shows the command, the reply and the board's event
    playwright_sync.expect(page.locator("#log")).to_contain_text("PULSE_DONE")
    # emergency stop
    page.click("#estop")
    playwright_sync.expect(page.locator("#estop-banner")).to_be_visible()
    playwright_sync.expect(page.locator("#layer1-running")).to_have_text("stopped")
    assert not s.status.running and s.estop
    page.click("#layer1-start")
    playwright_sync.expect(_message(page)).to_contain_text("emergency stop is engaged")


def test_second_page_is_read_only_and_closing_the_tab_lets_the_watchdog_stop(browser, console):
    s, url = console
    a = browser.new_page()
    a.goto(url)
    a.wait_for_selector("#role:has-text('you control the robot')")
    b = browser.new_page()
    b.goto(url)
    b.wait_for_selector("#role:has-text('read-only')")
    b.click("#layer1-set")
    playwright_sync.expect(_message(b)).to_contain_text("this page is read-only: take control first")
    a.click("#layer1-set")  # preset 1 (controller 1)
    playwright_sync.expect(_message(a)).to_contain_text("OK")
    a.click("#layer1-start")
    playwright_sync.expect(b.locator("#layer1-running")).to_have_text("running")  # the viewer sees it live
    a.wait_for_timeout(1000)  # the page's heartbeats keep it running past the 300 ms watchdog
    assert s.status.running
    a.close()
    took = wait_for(lambda: not s.status.running, timeout=3.0)
    assert took < 1.0, took  # the websocket closes at once; 300 ms watchdog plus polls
    playwright_sync.expect(b.locator("#link-watchdog")).to_contain_text("TRIPPED")
    b.click("#take-control")
    b.wait_for_selector("#role:has-text('you control the robot')")


@pytest.mark.hil
def test_the_browser_at_the_pins_of_the_firmware_in_simavr(browser, simavr_console):
    """The page against the firmware in simavr, checked in simavr's pin log: the stroke moves the
    servo pulses, FIRE 2:4 pulses that solenoid for the commanded 150 ms, the emergency stop and,
    after the tab closes, the watchdog send the servos to neutral."""
    s, url, board = simavr_console
    page = browser.new_page()
    page.goto(url)
    page.wait_for_selector("#role:has-text('you control the robot')")
    page.click("#layer1-set")  # preset 1 (controller 1)
    playwright_sync.expect(_message(page)).to_contain_text("set stroke of layer 1: OK")
    before = len(board.log().pulses("B1"))
    page.click("#layer1-start")
    playwright_sync.expect(page.locator("#layer1-running")).to_have_text("running")
    page.wait_for_timeout(800)  # more than one stroke cycle (0.6 s)
    widths = [us(w) for _, w in board.log().pulses("B1")[before:]]
    print(f"servo 1 pulses while the stroke runs: {min(widths):.0f}..{max(widths):.0f} us")
    # Neutral is 1500 us; the pin log reads it 0.1-0.2 us long (the pulse ISR's entry latency), so 1 us slack.
    assert max(widths) > 1800 and min(widths) < 1501, (min(widths), max(widths))
    # ARM -> FIRE 2:4 with 150 ms through the confirmation: the solenoid's pin, the page
    page.click("#slot-2-4")
    page.click("#arm")
    playwright_sync.expect(page.locator("#slot-2-4")).to_have_attribute("data-state", "armed")
    page.fill("#pulse-ms", "150")
    page.click("#fire")
    playwright_sync.expect(page.locator("#confirm-text")).to_contain_text("layer 2 slot 4")
    page.click("#confirm-fire")
    playwright_sync.expect(page.locator("#slot-2-4")).to_have_attribute("data-state", "detached")
    playwright_sync.expect(_message(page)).to_contain_text("FIRE 2:4: OK")
    wait_for(lambda: len(board.log().pulses(SOLENOID_2_4)) == 1, timeout=2.0)
    pulse_us = us(board.log().pulses(SOLENOID_2_4)[0][1])
    print(f"solenoid 2:4 pulse: {pulse_us:.1f} us (commanded 150 ms)")
    assert abs(pulse_us - 150_000) < PULSE_TOL_US
    # emergency stop during a 500 ms pulse of 2:3 (after 2:4's 1 s cool-down): the board's ESTOP
    # cuts the pulse under way, and the servos go to neutral
    page.wait_for_timeout(1100)
    page.click("#slot-2-3")
    page.click("#arm")
    playwright_sync.expect(page.locator("#slot-2-3")).to_have_attribute("data-state", "armed")
    page.fill("#pulse-ms", "500")
    page.click("#fire")
    page.click("#confirm-fire")
    playwright_sync.expect(_message(page)).to_contain_text("FIRE 2:3: OK")
    page.click("#estop")
    playwright_sync.expect(page.locator("#estop-banner")).to_be_visible()
    playwright_sync.expect(page.locator("#layer1-running")).to_have_text("stopped")
    wait_for(lambda: len(board.log().pulses(SOLENOID_2_3)) == 1, timeout=2.0)
    cut_ms = us(board.log().pulses(SOLENOID_2_3)[0][1]) / 1000
    print(f"solenoid 2:3: the 500 ms pulse was cut by the e-stop button after {cut_ms:.0f} ms")
    assert cut_ms < 450, cut_ms
    assert s.status.estop and not s.status.solenoid_on   # the board's own latch
    wait_for(lambda: all(abs(us(w) - 1500) < 1 for _, w in board.log().pulses("B1")[-3:]), timeout=1.0)
    page.click("#clear-estop")
    playwright_sync.expect(page.locator("#estop-banner")).to_be_hidden()
    page.click("#layer1-start")
    playwright_sync.expect(page.locator("#layer1-running")).to_have_text("running")
    # flapping again: a pulse of the last ten (200 ms) off neutral. Waited for, not read after a
    # fixed 600 ms: on a loaded machine the stroke's start reached the pin log late, and the ten
    # pulses read then were still the stop's neutral ones (one CI run)
    wait_for(lambda: any(abs(us(w) - 1500) > 100 for _, w in board.log().pulses("B1")[-10:]), timeout=3.0)
    # close the tab: the host goes quiet, the board's watchdog stops the servos
    page.close()
    took = wait_for(lambda: not s.status.running, timeout=3.0)
    print(f"watchdog stopped the stroke {took * 1000:.0f} ms after the tab closed")
    assert took < 1.0, took
    wait_for(lambda: all(abs(us(w) - 1500) < 1 for _, w in board.log().pulses("B1")[-3:]), timeout=1.0)
    assert s.status.watchdog_tripped


MISSION_TOML = """
[[event]]
time_s = 0.5
detach = [2, 4]

[[event]]
time_s = 1.0
layer_off = 1
"""


def test_mission_load_preview_run_pause_abort_in_the_browser(browser, console, tmp_path):
    s, url = console
    plan = tmp_path / "plan.toml"
    plan.write_text(MISSION_TOML)
    page = browser.new_page()
    page.goto(url)
    page.wait_for_selector("#role:has-text('you control the robot')")
    # a file out of order is refused on the host, naming the event
    bad = tmp_path / "bad.toml"
    bad.write_text(MISSION_TOML.replace("1.0", "0.2"))
    page.set_input_files("#mission-file", str(bad))
    page.click("#mission-load")
    playwright_sync.expect(_message(page)).to_contain_text("out of order")
    page.set_input_files("#mission-file", str(plan))
    page.fill("#mission-duration", "6")
    page.click("#mission-load")
    playwright_sync.expect(page.locator("#mission-state")).to_have_text("loaded")
    playwright_sync.expect(page.locator("#mission-events")).to_contain_text("detach 2:4")
    page.click("#mission-preview")
    playwright_sync.expect(page.locator("#mission-summary")).to_contain_text("predicted: mean speed", timeout=120_000)
    inked = page.evaluate("""() => { const c = document.querySelector('#mission-path');
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let n = 0; for (let i = 3; i < d.length; i += 4) if (d[i]) n++; return n; }""")
    assert inked > 200, inked  # the path (2 px wide), its markers and the caption were drawn
    page.click("#mission-run")
    playwright_sync.expect(page.locator("#mission-state")).to_have_text("running")
    playwright_sync.expect(page.locator("#slot-2-4")).to_have_attribute("data-state", "detached")
    page.click("#mission-pause")
    playwright_sync.expect(page.locator("#mission-state")).to_have_text("paused")
    wait_for(lambda: not s.status.running, timeout=1.0)
    playwright_sync.expect(page.locator("#mission-pause")).to_have_text("Resume")
    page.click("#mission-pause")
    playwright_sync.expect(page.locator("#mission-state")).to_have_text("running")
    page.click("#mission-abort")
    playwright_sync.expect(page.locator("#mission-state")).to_have_text("done (aborted)")
    assert not s.status.running
    assert s.missions.snapshot()["executed"][0]["reply"] == "OK"
