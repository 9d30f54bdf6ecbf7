"""The numbers the paper states, which ``flapping-ros paper`` prints beside its own (no ROS).

Table 1 of Pomerenk & Ristroph (the current study's value and the previous studies it quotes)
and the lower edge of the hysteresis loop from the stepwise sweeps (section 4). These are the
pipeline's comparison values; the tests keep their own, independent transcription of the
paper (test/paper_reference.py).
"""

#: Table 1 of the paper, and the other headline values its text gives: name ->
#: {'paper': the current study's value, 'previous': [(value, reference), ...]}.
PAPER_VALUES = {
    're_f_star': {'paper': 25, 'previous': [('20 to 55', 'Vandenberghe et al. 2004'),
                                            ('15 to 50', 'Alben & Shelley 2005')]},
    'st_star': {'paper': 0.2, 'previous': [('0.2 to 0.4', 'Taylor et al. 2003'),
                                           ('0.21 to 0.25', 'Nudds et al. 2004'),
                                           ('0.15 to 0.2', 'Alben & Shelley 2005')]},
    'tau_star': {'paper': 2.5, 'previous': []},
    'hysteresis_lower_edge': {'paper': 18, 'previous': []},
}


def paper_value(name):
    """The paper's own value of ``name`` (a key of :data:`PAPER_VALUES`)."""
    return PAPER_VALUES[name]['paper']
