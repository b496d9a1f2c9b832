"""Deadbeat control's studies (chapter 5), beside chapter 3's ``slipopt.accuracy``: the
apex-sequence tracking runs of section 5.3 (``tracking``, their figures in ``figures``) and the
thesis's controllers as nested line searches, the baseline the single-NLP solves are compared
with (``nested``). They use controllers; no controller uses them."""
