"""The paper's report: the comparison scenarios flown and written up (``comparisons``,
``quadfmu report``), and the analyses of the law as implemented (``lyapunov``,
``fidelity``). It may use numpy and scipy; nothing here runs inside an FMU."""
