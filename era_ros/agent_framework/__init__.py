"""The paper's agent framework, free of ROS: prompts, response format and parser, context manager,
visual description, the process-level reward, and the one turn-prompt builder."""
