"""Plug-in tasks "charger" and "usb" (paper Sec. IV-B (i), (ii)): insert a grasped plug's rectangular pin.

constants (geometry, thresholds, PHASES), objects (plug and socket MJCF), env (ChargerPlugIn,
USBPlugIn), labels (label_plug_in), metrics (plug_in_metrics), expert (PlugInExpert,
BlindInsertionExpert), validity (blind_insertion), spec (CHARGER, USB: the declarations).
"""
