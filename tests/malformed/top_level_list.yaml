# malformed: the document is a list
- name: paper_5_1_singularity
- robot: {kind: planar}
