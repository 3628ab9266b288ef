# no metrics logged (result.json and plots are still written)
name: none
