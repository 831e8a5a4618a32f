"""Install the aux-stack `ros2` shim into the venv only when no real ros2cli is present."""
import os
import pathlib
import shutil
import stat
import sys

MARKER = 'AUX-STACK-ROS2-SHIM'


def real_ros2cli(venv: pathlib.Path) -> str:
    """Path of a real ros2 on PATH (outside this venv's shim), or '' when there is none."""
    venv_bin = str(venv / 'bin')
    path = os.pathsep.join(p for p in os.environ.get('PATH', '').split(os.pathsep)
                           if p and os.path.realpath(p) != os.path.realpath(venv_bin))
    found = shutil.which('ros2', path=path)
    if found:
        try:
            if MARKER in pathlib.Path(found).read_text(errors='ignore')[:400]:
                return ''
        except OSError:
            pass
        return found
    return ''


def main(venv_arg: str) -> int:
    venv = pathlib.Path(venv_arg).resolve()
    target = venv / 'bin' / 'ros2'
    real = real_ros2cli(venv)
    ours = target.exists() and MARKER in target.read_text(errors='ignore')[:400]
    if real:
        if ours:
            target.unlink()
            print(f'[setup] real ros2cli found at {real}: removed the aux-stack ros2 shim')
        return 0
    source = pathlib.Path(__file__).with_name('ros2_shim.py')
    text = f'#!{venv / "bin" / "python"}\n' + source.read_text().split('\n', 1)[1]
    if not target.exists() or target.read_text() != text:
        target.write_text(text)
        target.chmod(target.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
        print('[setup] no ros2cli found: installed the aux-stack ros2 stand-in '
              '(run, pkg, node, topic, param, bag) into .venv/bin')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1]))
