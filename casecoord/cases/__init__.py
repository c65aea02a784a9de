"""The case library: the file format (``model``), loading and checking (``library``), the symbolic execution of a
play (``play``), coach-worded errors (``messages``), the JSON Schema (``schema``), synthetic libraries
(``synthetic``) and experiment 1's case selection (``trialset``)."""
