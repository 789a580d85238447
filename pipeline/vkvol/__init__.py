"""vkvol: scenes, jobs and the command-line tool around the Vulkan volume runner."""

__version__ = "0.1.0"
