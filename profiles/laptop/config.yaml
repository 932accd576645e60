# Snakemake profile for a laptop: snakemake --profile profiles/laptop all
cores: 2
rerun-incomplete: true
printshellcmds: false
keep-going: false
