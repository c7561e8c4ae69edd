# Only chapters that exist are listed. The chapters are numbered, so a figure reads
# "Figure 2.3" (chapter 2, third figure) and is never mistaken for one of the paper's.
format: jb-book
root: intro
parts:
  - caption: Chapters
    numbered: true
    chapters:
      - file: notebooks/01_framework
      - file: notebooks/02_reachability
      - file: notebooks/03_convergence
      - file: notebooks/04_sinks
      - file: notebooks/05_workspace
      - file: notebooks/06_other_arm
      - file: notebooks/07_tasks
      - file: notebooks/08_truth
      - file: notebooks/09_time
      - file: notebooks/10_report
      - file: notebooks/11_your_arm
      - file: notebooks/12_pose_arm
      - file: notebooks/13_panda
  - caption: Reference
    chapters:
      - file: notation
      - file: reproduction_notes
      - file: related_work
      - file: bibliography
