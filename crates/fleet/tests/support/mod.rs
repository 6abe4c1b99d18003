pub mod yaml_mutations;
