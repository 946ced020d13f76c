"""Taking the controller out of Python: C source export and FMI co-simulation.

* :mod:`.nmpc_c` -- the NMPC step as a self-contained C99 package (CasADi-generated functions,
  a C port of the fast SQP and the controller's fallbacks, DAQP's C solver, Makefile, harness);
* :mod:`.cbind` -- that C step behind :class:`truckcool.control.base.Controller` (ctypes), and
  the replay files of recorded runs the harness reads;
* :mod:`.fmu` -- the step as an FMI 2.0 co-simulation FMU, and that FMU as a controller of
  truckcool's closed loop (through FMPy);
* :mod:`.plant_fmu` -- a user's plant FMU behind the plant interface of the simulator
  (``simulate --plant-fmu``), and truckcool's own plant exported as one.
"""
