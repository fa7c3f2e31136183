"""The main job: learn skills from the bundled recordings, prove them in simulated trials and
write an HTML report (``sctlearn demo``; see ``docs/demo.md``).

* :func:`run_demo` — every stage of every task, the report folder, a :class:`Summary`;
* :data:`DEMO_TASKS` / :class:`DemoTask` — the bundled tasks, or one's own recordings;
* :mod:`sctlearn.demo.stages` — one function per stage; :mod:`sctlearn.demo.report` — the page.
"""

from sctlearn.demo.run import MARKER, StageEvent, Summary, TaskSummary, check_out_dir, run_demo
from sctlearn.demo.stages import DEMO_TASKS, DemoTask, demos_dir, parse_tasks

__all__ = [
    "DEMO_TASKS",
    "DemoTask",
    "MARKER",
    "StageEvent",
    "Summary",
    "TaskSummary",
    "check_out_dir",
    "demos_dir",
    "parse_tasks",
    "run_demo",
]
