"""synthsurg: synthetic stereo endoscopic video with exact ground truth, in the SurgT format.

`import synthsurg` and the SurgT toolkit (`synthsurg.surgt`, `synthsurg.trackers`) need only
numpy, OpenCV and PyYAML; rendering modules import Mitsuba lazily.
"""

__version__ = "0.1.0"
