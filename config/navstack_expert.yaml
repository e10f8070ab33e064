# The privileged expert's DWA (keys are navstack_node's ~expert/NAME), over
# DwaConfig::expert(): the true people, the baseline's 2 s horizon and social weight 6, with
# social patience (decision 0031: a 3 s horizon and weight 9 held it in doors and corridors).
sim_time: 2.0                 # s
social_weight: 6.0
social_patience: 8.0          # s without progress before the social relief
social_relief: 0.2
progress_timeout: 15.0        # s without progress -> re-plan + recovery
predict_people: false
# max_linear_speed / max_angular_speed default to config/robot.yaml's speed limits.
replan_on_cut_off: false       # the DWA re-plans only when stuck; the global planner owns the route (decision 0030)
