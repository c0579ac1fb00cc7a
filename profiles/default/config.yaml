# Picked up automatically by snakemake (the workflow's default profile).
# A cycle killed mid-run leaves the interrupted job's outputs marked
# incomplete; rerunning then redoes exactly those jobs (the generator resumes
# from its own checkpoint) instead of stopping with IncompleteFilesException.
rerun-incomplete: true
