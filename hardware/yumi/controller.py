"""The one link to the IRC5 controller: an `abb_robot_client` RWS client that can never hang.

The RWS client sets no timeouts of its own, so `connect` first probes the URL with a short HTTP
request and then bounds every request of the client's session. Everything the backend asks of
the controller goes through `RwsController`, which turns each failure into a typed error:
`MotionTimeout` when the controller stops answering or a motion overruns, `ControllerError` for
a refusal or an error in its event log.

Motion programs run through `abb_motion_program_exec`'s controller-side module, set up for the
YuMi's tasks: `T_ROB_L` reads `motion_program.bin` and `T_ROB_R` reads `motion_program2.bin` from
the RAMDISK (that module's T_ROB1/T_ROB2 convention mapped onto the YuMi's task names, with
`task_list` naming T_ROB_L and T_ROB_R for SyncMoveOn). The Python client of that package keys
its file names to T_ROB<n> and waits without a deadline, so uploading, starting and waiting are
done here.
"""
from __future__ import annotations

import time
import urllib.error
import urllib.request
from typing import Any, Callable, Mapping

from hardware.interfaces import Arm, HardwareError, MotionTimeout
from hardware.yumi.errors import ControllerError, YumiUnavailable
from hardware.yumi.motion import RobTarget

TASKS: dict[Arm, str] = {"left": "T_ROB_L", "right": "T_ROB_R"}
MECHUNITS: dict[Arm, str] = {"left": "ROB_L", "right": "ROB_R"}
PROGRAM_FILES: dict[Arm, str] = {"left": "motion_program.bin", "right": "motion_program2.bin"}
POLL_S = 0.05  # execution-state polling period while a program runs
EVENT_ERROR = 3  # event log message type of an error (1 info, 2 warning)
EVENT_SEQNUM_WRAP = 65536  # the event log's sequence numbers are 16-bit


def probe(url: str, timeout_s: float) -> None:
    """Raise `YumiUnavailable` unless an HTTP server answers at `url` within `timeout_s`.

    Any HTTP answer counts (RWS replies 401 before digest authentication). Proxies are bypassed:
    the controller sits on the cell's own network.
    """
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    try:
        opener.open(url, timeout=timeout_s).close()
    except urllib.error.HTTPError:
        return
    except (OSError, ValueError) as error:
        raise YumiUnavailable(f"no robot controller answers at {url} within {timeout_s} s ({error})") from None


def bound_session(session: Any, timeout_s: float, timeout_error: type[BaseException]) -> None:
    """Give every request of a requests-style `session` a timeout, reported as `TimeoutError`."""

    send = session.request

    def request(method, url, **kwargs):
        kwargs.setdefault("timeout", timeout_s)
        try:
            return send(method, url, **kwargs)
        except timeout_error as error:
            raise TimeoutError(f"{method} {url}: no answer within {timeout_s} s") from error

    session.request = request
    session.trust_env = False  # no proxies from the environment


def connect(url: str, username: str, password: str, timeout_s: float, rws_class: Callable, timeout_error: type[BaseException]) -> "RwsController":
    """Probe, build the RWS client with bounded requests, and check the controller can move."""
    probe(url, timeout_s)
    rws = rws_class(url, username, password)
    session = getattr(rws, "_session", None)
    if session is None:
        raise YumiUnavailable("this abb_robot_client version keeps no requests session in RWS._session, so its requests cannot be bounded")
    bound_session(session, timeout_s, timeout_error)
    controller = RwsController(rws, url, session=session)
    try:
        state = controller.call("read the controller state", rws.get_controller_state)
    except HardwareError as error:
        raise YumiUnavailable(str(error)) from None
    if state != "motoron":
        raise YumiUnavailable(f"the controller at {url} is in state {state!r}; switch the motors on (state 'motoron')")
    return controller


class RwsController:
    """Typed, time-bounded access to the controller for the robot and its grippers."""

    def __init__(self, rws: Any, url: str, *, session: Any = None, clock: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep):
        self.rws = rws
        self.url = url
        self._session = session
        self._clock = clock
        self._sleep = sleep

    def call(self, what: str, function: Callable, *args, **kwargs):
        """Run one RWS call; its client raises bare exceptions, so they are all typed here."""
        try:
            return function(*args, **kwargs)
        except HardwareError:
            raise
        except TimeoutError as error:
            raise MotionTimeout(f"the controller at {self.url} did not answer ({what}): {error}") from None
        except Exception as error:  # noqa: BLE001 - the RWS client raises plain Exception and AssertionError
            raise ControllerError(f"could not {what} at {self.url}: {error}") from None

    # -- state --------------------------------------------------------------------------------
    def flange(self, arm: Arm) -> RobTarget:
        """The arm's current tool0 pose in the world frame (wobj0), as the controller reports it."""
        state = self.call(f"read the {arm} arm's pose", self.rws.get_robtarget, mechunit=MECHUNITS[arm], tool="tool0", wobj="wobj0", coordinate="Wobj")
        return RobTarget(
            tuple(float(v) for v in state.trans),
            tuple(float(v) for v in state.rot),
            tuple(int(round(float(c))) for c in state.robconf),
            float(state.extax[0]),
        )

    # -- motion -------------------------------------------------------------------------------
    def run(self, programs: Mapping[Arm, bytes], timeout_s: float) -> None:
        """Upload and run one program per arm (both tasks at once); blocks until done or `timeout_s`."""
        if not programs or any(arm not in TASKS for arm in programs):
            raise ValueError(f"programs must map some of {tuple(TASKS)} to program bytes, got {sorted(programs)}")
        execution = self.call("read the RAPID execution state", self.rws.get_execution_state).ctrlexecstate
        if execution != "stopped":
            raise ControllerError(f"RAPID is {execution!r} at {self.url}; it must be stopped before a motion program starts")
        state = self.call("read the controller state", self.rws.get_controller_state)
        if state != "motoron":
            raise ControllerError(f"the controller at {self.url} is in state {state!r}; motions need 'motoron'")
        before = self._last_event()
        ramdisk = self.call("read the RAMDISK path", self.rws.get_ramdisk_path)
        self.call("reset the program pointer", self.rws.resetpp)
        for arm, program in programs.items():
            self.call(f"upload the {arm} motion program", self.rws.upload_file, f"{ramdisk}/{PROGRAM_FILES[arm]}", program)
        tasks = [TASKS[arm] for arm in programs]
        started = self._clock()
        self.call(f"start {', '.join(tasks)}", self.rws.start, cycle="once", tasks=tasks)
        while self.call("read the RAPID execution state", self.rws.get_execution_state).ctrlexecstate == "running":
            if self._clock() - started > timeout_s:
                self._abort_overrun(tasks, timeout_s)
            self._sleep(POLL_S)
        self._raise_logged_errors(before, tasks)

    def _abort_overrun(self, tasks: list[str], timeout_s: float) -> None:
        try:
            self.call("stop RAPID", self.rws.stop)
            outcome = "RAPID stopped"
        except HardwareError as error:
            outcome = f"stopping RAPID failed too: {error}"
        raise MotionTimeout(f"{', '.join(tasks)} still running after {timeout_s} s at {self.url}; {outcome}")

    def _last_event(self) -> int | None:
        """Sequence number of the newest event (the client lists the log newest first)."""
        entries = self.call("read the event log", self.rws.read_event_log)
        return entries[0].seqnum if entries else None

    def _raise_logged_errors(self, before: int | None, tasks: list[str]) -> None:
        entries = self.call("read the event log", self.rws.read_event_log)
        for entry in entries:
            newer = before is None or 0 < (entry.seqnum - before) % EVENT_SEQNUM_WRAP < EVENT_SEQNUM_WRAP // 2
            if newer and entry.msgtype >= EVENT_ERROR:
                raise ControllerError(f"{', '.join(tasks)} failed at {self.url}: {entry.title}: {entry.desc}")

    # -- I/O ----------------------------------------------------------------------------------
    def set_analog(self, signal: str, value: float, network: str, unit: str) -> None:
        self.call(f"set {signal}", self.rws.set_analog_io, signal, value, network, unit)

    def set_digital(self, signal: str, value: bool, network: str, unit: str) -> None:
        self.call(f"set {signal}", self.rws.set_digital_io, signal, int(value), network, unit)

    def get_analog(self, signal: str, network: str, unit: str) -> float:
        return float(self.call(f"read {signal}", self.rws.get_analog_io, signal, network, unit))

    def close(self) -> None:
        if self._session is not None:
            self._session.close()
            self._session = None
