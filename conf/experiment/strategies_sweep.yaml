# @package _global_
# Compare the paper's four strategies and ours over K on the synthetic world:
#   vpcframe -m experiment=strategies_sweep
hydra:
  sweeper:
    params:
      strategy: time,location,time_appearance,location_appearance,grid_heading,appearance_graph
      seed: 0,1
