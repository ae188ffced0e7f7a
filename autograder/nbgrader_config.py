"""nbgrader configuration of the course: solutions/ is nbgrader's source, exercises/ its release.

Used by `rlcourse build exercises` and by instructors directly from this folder (README.md, nbgrader):
    nbgrader generate_assignment ex1 --force    # registers ex1 in the gradebook
    nbgrader autograde ex1
Working files (gradebook, submitted/, autograded/, feedback/) live under build/nbgrader/.

Autograde executes nothing: its Execute step is replaced by the course's grading engine (EngineGrades),
which grades the submitted file in isolated processes, hidden checks included, and writes each test
cell's output so that nbgrader records the engine's points (the same as `rlcourse grade`).
"""

import os
import warnings

from nbconvert.preprocessors import ClearMetadataPreprocessor
from nbgrader.preprocessors import AssignLatePenalties, CheckCellMetadata, IgnorePattern, LimitOutput, SaveAutoGrades

from rlcourse.grading.nbgrader_autograde import EngineGrades

# nbgrader 0.9 under SQLAlchemy 2 warns about its own autoflush when autograde adds a submission (harmless)
warnings.filterwarnings("ignore", message=r"Object of type <Submitted\w+> not in session", module=r"nbgrader\.api")

c = get_config()  # noqa: F821 (provided by nbgrader when it loads this file)

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
work = os.environ.get("RLCOURSE_NBGRADER_WORK", os.path.join(root, "build", "nbgrader"))
os.makedirs(work, exist_ok=True)

c.CourseDirectory.course_id = "rlcourse"
c.CourseDirectory.root = root
c.CourseDirectory.source_directory = "solutions"
c.CourseDirectory.release_directory = "exercises"
c.CourseDirectory.submitted_directory = os.path.join(work, "submitted")
c.CourseDirectory.autograded_directory = os.path.join(work, "autograded")
c.CourseDirectory.feedback_directory = os.path.join(work, "feedback")
c.CourseDirectory.db_url = "sqlite:///" + os.path.join(work, "gradebook.db")
c.CourseDirectory.ignore = [".ipynb_checkpoints", "*.pyc", "__pycache__"]

c.ClearSolutions.code_stub = {"python": "# YOUR CODE HERE\nraise NotImplementedError()"}
c.ClearSolutions.text_stub = "YOUR ANSWER HERE"
c.Execute.timeout = 600  # `nbgrader validate` only (each question has its own limit in course.toml)
c.GenerateAssignment.create_assignment = True
c.OverwriteCells.add_missing_cells = True  # a deleted test cell comes back and gets the engine's points
# nbgrader's default list with Execute (a kernel running the submission) replaced by the grading engine
c.Autograde.autograde_preprocessors = [
    EngineGrades,
    IgnorePattern,
    ClearMetadataPreprocessor,
    LimitOutput,
    SaveAutoGrades,
    AssignLatePenalties,
    CheckCellMetadata,
]
