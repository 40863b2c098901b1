//! Control laws: the four-stage sequencer and the baseline servo laws.
