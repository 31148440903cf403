"""The README's Python example runs as written and learns: the block after the marker
comment in README.md, run by this interpreter in a fresh process."""
import ast
import os
import re
import subprocess
import sys

from conftest import SOURCE_DIR

MARKER = "<!-- README example: python/tests/test_readme.py runs this block as written -->"


def test_the_readme_example_runs_and_scores_its_q_learning_exactly():
    readme = (SOURCE_DIR / "README.md").read_text()
    assert MARKER in readme, "the README's example block lost its marker"
    block = re.search(r"```python\n(.*?)```", readme[readme.index(MARKER):], re.S)
    code = block.group(1)
    assert len(code.strip().splitlines()) <= 12, "the example stays about ten lines"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=600, env=os.environ.copy())
    assert result.returncode == 0, result.stderr
    report = ast.literal_eval(result.stdout.strip())
    assert set(report) >= {"score", "optimal_score", "gap", "optimal_action_share", "solved"}
    assert report["game"] == "three"
    # One million steps of Q-learning (seeded throughout) come within 1 of the optimum 23.18;
    # the random policy scores -784.
    assert report["gap"] < 1.0, report
