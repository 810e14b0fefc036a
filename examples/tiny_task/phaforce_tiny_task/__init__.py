"""TablePress, task "table-press": press the closed gripper onto the table with 10 N for half a second.

An example task package (docs/adding_a_task.md walks through it): constants (the press target, thresholds,
PHASES), env (TablePress), labels (label_table_press), expert (TablePressExpert), spec (TABLE_PRESS: the
declaration, found through the entry point of pyproject.toml).
"""
