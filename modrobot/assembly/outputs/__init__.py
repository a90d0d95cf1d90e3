"""What a build writes: MJCF, the scene, the report, the build folder, and the checks
of the written files."""
