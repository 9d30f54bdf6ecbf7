"""Offline St and tau' of a recorded rig, segment by segment, beside the model's predictions.

No ROS import: works on any machine with numpy/scipy and the bag (see flapping_ros.bag).

0. The recording is split into runs (one start of one rig, one publisher:
   :mod:`~flapping_ros.recording.runs`, :mod:`~flapping_ros.recording.traces`); each run is
   analysed on its own.
1. Segments of constant physics: :mod:`~flapping_ros.recording.segments`.
2. Each segment: :func:`~flapping_ros.recording.segment_results.analyze_segment` (half-stroke
   averages, tau' fit, terminal state, the model's predictions).
"""
import dataclasses

from flapping_ros.recording.segment_results import analyze_segment
from flapping_ros.recording.segments import split_segments
from flapping_ros.recording.traces import read_run_traces
from flapping_ros.util.errors import FlappingInputError


@dataclasses.dataclass
class Analysis:
    """The analysis of a whole bag."""

    bag: dict                  # BagReader.summary()
    warnings: list
    segments: list             # SegmentData, rig by rig, run by run, in time order
    traces: list               # RunTrace, one per run
    runs: list = dataclasses.field(default_factory=list)   # run_report.RunResult per trace

    @property
    def results(self):
        return [s.result for s in self.segments]


def analyze_bag(path, progress=None, node=None):
    """Read a bag and analyse every segment of every run of every rig in it.

    ``node``: analyse only that node's runs (``--node``), e.g. when two rigs published on one
    namespace's topics.
    """
    from flapping_ros.bag.reader import BagReader
    from flapping_ros.recording.run_report import run_result

    bag = BagReader(path)
    if progress is not None:
        progress(f'reading {bag.mcap_path} ({bag.message_count} messages)')
    traces = read_run_traces(bag, progress, node)
    segments, runs = [], []
    for trace in traces:
        if len(trace.time) == 0:
            raise FlappingInputError(
                f'{bag.mcap_path}: rig {trace.namespace} has no odom messages; '
                'record while the rig runs')
        parts = split_segments(trace)
        runs.append(run_result(trace))
        for i, segment in enumerate(parts):
            if progress is not None:
                progress(f'rig {trace.namespace} {trace.label}: segment {i + 1} of '
                         f'{len(parts)} (Re_f = {segment.parameters.re_f:g}): fit and model '
                         'prediction')
            segments.append(analyze_segment(trace, segment))
    return Analysis(bag.summary(), list(bag.warnings), segments, traces, runs)
