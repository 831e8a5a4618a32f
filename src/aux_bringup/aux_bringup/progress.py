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
