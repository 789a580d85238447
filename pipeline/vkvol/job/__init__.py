"""The job: the one contract between the pipeline and the runner (docs/job-format.md).

`vkvol.job.build` makes a job from a scene.
"""
