"""
Progress of a long run on stderr: one updating tqdm line on a terminal, a few lines in a log.
Shared by `run_graph` (the played steps) and `run_route` (the simulated steps).
"""
from __future__ import annotations


class Progress:
    """
    The steps done: one updating tqdm line on a terminal, a line per part of the run in a log.
    In a log (not a tty) a run in ``quarters`` parts gives quarters + 1 lines, not one per update.
    """

    def __init__(self, stream, prefix='[run_graph]', quarters=4):
        self.stream, self.prefix, self.quarters = stream, prefix, quarters
        self.bar, self.reported = None, -1

    def update(self, done: int, total: int, t_s: float, wall_s: float) -> None:
        speed = t_s / wall_s if wall_s > 0 else 0.0
        if self.stream.isatty():
            from tqdm import tqdm
            if self.bar is None:
                self.bar = tqdm(total=total, desc=self.prefix, unit='step', file=self.stream, dynamic_ncols=True)
            self.bar.set_postfix_str(f't={t_s:.0f} s, {speed:.0f}x real time', refresh=False)
            self.bar.update(done - self.bar.n)
            return
        quarter = int(self.quarters * done / total) if total else self.quarters
        if quarter > self.reported:
            self.reported = quarter
            self.stream.write(f'{self.prefix} {done}/{total} steps ({100.0 * done / max(total, 1):.0f} %), '
                              f't={t_s:.0f} s, {speed:.0f}x real time{_eta(done, total, wall_s)}\n')
            self.stream.flush()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _eta(done: int, total: int, wall_s: float) -> str:
    if done <= 0 or done >= total or wall_s <= 0:
        return ''
    return f', about {(total - done) * wall_s / done / 60.0:.1f} min left'


class TaskProgress:
    """
    A study's tasks: one tqdm bar on a terminal (done, failed, running), lines in a log.

    In a log (not a tty) one line each time another tenth of the tasks is done, and at the end, with the
    ETA from this run's rate.
    """

    def __init__(self, stream, total: int, initial: int = 0, prefix: str = '[study] tasks', enabled: bool = True,
                 clock=None):
        import time
        self.stream, self.total, self.done, self.prefix = stream, total, initial, prefix
        self.enabled, self.clock = enabled, clock or time.monotonic
        self.start_done, self.start_s = initial, self.clock()
        self.failed = self.running = 0
        self.bar = None
        self.tty = bool(enabled and stream.isatty())
        self.reported = -1 if initial == 0 else self._tenth()
        if self.tty:
            from tqdm import tqdm
            self.bar = tqdm(total=total, initial=initial, desc='tasks', unit='task', file=stream, dynamic_ncols=True)

    def _tenth(self) -> int:
        return 10 * self.done // self.total if self.total else 10

    def finished(self, failed: bool) -> None:
        self.done += 1
        self.failed += bool(failed)
        if self.bar is not None:
            self.bar.update(1)
        elif self.enabled and (self._tenth() > self.reported or self.done == self.total):
            self.reported = self._tenth()
            self._line()

    def set_running(self, running: int) -> None:
        self.running = running
        if self.bar is not None:
            self.bar.set_postfix(failed=self.failed, running=running, refresh=True)

    def _line(self) -> None:
        ran, wall_s = self.done - self.start_done, self.clock() - self.start_s
        eta = _eta(ran, ran + self.total - self.done, wall_s)
        share = 100.0 * self.done / max(self.total, 1)
        self.stream.write(f'{self.prefix} {self.done}/{self.total} done ({share:.0f} %),'
                          f' {self.failed} failed, {self.running} running{eta}\n')
        self.stream.flush()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None
