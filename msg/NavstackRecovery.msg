# A no-progress recovery of the Nav. Stack's (or expert's) DWA, published on
# navstack/recovery when one starts (the stamp is the tick's).
Header header
string behaviour   # escape, replan, clear, backup, spin or wait; none when none could start
string reason      # why the behaviours tried before it could not start ("" when the first did)
uint32 count       # recoveries since the goal
