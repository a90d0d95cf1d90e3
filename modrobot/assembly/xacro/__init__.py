"""xacro expansion of module macros: the sandbox module xacro runs in, and shortcuts
through xacro's slow paths that give exactly what plain xacro gives."""
