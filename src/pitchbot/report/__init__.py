"""``pitchbot reproduce``: the whole paper, end to end, into a report folder.

:func:`reproduce` runs the stages of :mod:`pitchbot.report.stages` (symbolic
derivation, global searches in both planes, the two- and three-variable studies
and the independent-control ranges, the vertical throws V1 and V2, the animation
of the base throw, the comparison with the paper's numbers) through the
resumable pipeline of :mod:`pitchbot.report.pipeline`, and writes:

===============================  ==================================================
``report.html``                  one self-contained page (figures and animation
                                 embedded; no server, no network; :mod:`.html`)
``figures/*.png``, ``*.svg``     every figure in both formats
``tables/*.csv``                 every table
``throws/<name>/torque.csv``     each planned throw's torque command at 1 kHz, and
``throws/<name>/plan.json``      its plan (as ``pitchbot plan --export``)
``atlases/*.parquet``            the atlases of both global searches
``animation/base-throw.gif``     the animated base throw
``derivation/derivation.tex``    the derived equations (LaTeX; ``.txt``: plain text)
``params/*.toml``                the parameters in force (``--config`` files)
``numbers.json``                 every number, without run times or dates
``report.json``                  how it was made: version, settings, seeds, times
``.pitchbot-manifest.json``      every file written, with its SHA-256: what makes
                                 the folder a report that may be replaced
===============================  ==================================================

Modules: :mod:`.pipeline` (settings, stages with markers, atomic move),
:mod:`.stages` (the work), :mod:`.compare` (the paper's numbers against ours),
:mod:`.html` (the page), :mod:`.frames` (the animation's time samples) and
:mod:`.plots` (the report's own figures: equations, animation, Figs. 17-19).
"""

from pitchbot.report.pipeline import ReportConfig, StageRecord, partial_dir_for, reproduce

__all__ = ["ReportConfig", "StageRecord", "partial_dir_for", "reproduce"]
