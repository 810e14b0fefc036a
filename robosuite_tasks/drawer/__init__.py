"""DrawerOpening, task "drawer" (paper Sec. IV-B (iii)): grasp the handle, break the detent, pull without binding.

constants (geometry, physics, thresholds, PHASES), grasp (the horizontal grasp frame), objects
(the cabinet MJCF), env (DrawerOpening), labels (label_drawer), metrics (drawer_metrics), expert
(DrawerExpert), validity (stiff_pull), spec (DRAWER: the declaration).
"""
