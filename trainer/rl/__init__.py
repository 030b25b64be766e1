"""Online RL, ERA's second stage: rollouts over the ROS graph (rollout), the critic (critic), the advantage
estimators (advantages), the PPO objectives (ppo_loss) and the PPO loop that joins them (ppo)."""
